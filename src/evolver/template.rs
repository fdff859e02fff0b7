//! Filling the `.fe` and `.cmd` templates under `templates/`.
//!
//! Placeholders are `{{name}}`. Filling is strict: a placeholder without a value,
//! or a value that no placeholder uses, is an error, so a template and its
//! generator cannot drift apart silently. Templates are compiled into the
//! binary with `include_str!`, so the tool runs from any directory.

use std::collections::BTreeMap;

use crate::error::{Result, TrimerError};

/// Values for one template fill, in insertion-independent (sorted) order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Values(BTreeMap<String, String>);

impl Values {
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// Sets a raw string value.
    pub(crate) fn set(&mut self, key: &str, value: impl Into<String>) -> &mut Self {
        self.0.insert(key.to_string(), value.into());
        self
    }

    /// Sets a float with full precision (round-trippable).
    pub(crate) fn num(&mut self, key: &str, x: f64) -> &mut Self {
        self.set(key, fmt_num(x))
    }
}

/// Formats a float so that evolver reads back the same double.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x:.17e}")
    }
}

/// Fills `text` (the template called `name`, for messages) with `values`.
pub(crate) fn fill(name: &str, text: &str, values: &Values) -> Result<String> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut used = std::collections::BTreeSet::new();
    let mut rest = text;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| TrimerError::Template {
            template: name.to_string(),
            reason: "unterminated `{{`".into(),
        })?;
        let key = after[..end].trim();
        let v = values.0.get(key).ok_or_else(|| TrimerError::Template {
            template: name.to_string(),
            reason: format!("no value for placeholder `{{{{{key}}}}}`"),
        })?;
        out.push_str(v);
        used.insert(key.to_string());
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    if let Some(unused) = values.0.keys().find(|k| !used.contains(*k)) {
        return Err(TrimerError::Template {
            template: name.to_string(),
            reason: format!("value `{unused}` is not used by any placeholder"),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_and_rejects_drift() {
        let mut v = Values::new();
        v.num("a", 0.5).set("b", "x");
        assert_eq!(fill("t", "{{a}}-{{ b }}", &v).unwrap(), "5.00000000000000000e-1-x");
        assert!(fill("t", "{{a}}", &v).unwrap_err().to_string().contains("`b` is not used"));
        assert!(fill("t", "{{a}}{{b}}{{c}}", &v).unwrap_err().to_string().contains("`{{c}}`"));
    }

    #[test]
    fn numbers_roundtrip() {
        for x in [0.1, -1.0 / 3.0, 1e-300, std::f64::consts::TAU] {
            assert_eq!(fmt_num(x).parse::<f64>().unwrap(), x);
        }
    }
}
