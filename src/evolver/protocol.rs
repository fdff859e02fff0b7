//! The typed protocol between the evolver scripts and the drivers: what a
//! script prints and how it is read back, one definition per record.
//!
//! A script reports through lines `TRIMER <key> <v1> <v2> ...`, printed by an
//! evolver `printf` statement. Each record here is a struct with named, typed
//! fields, declared once with, per field, its printf conversion and the
//! evolver expression printed. From that one declaration come both
//! - the evolver statement ([`Record::printf`]: `printf "TRIMER level %d
//!   %.17g ...\n", level, images*total_energy, ...`, without the closing `;`),
//!   which the generators put into the scripts (templates get it through a
//!   placeholder), and
//! - the parser of the printed line ([`Record::from_values`], used through
//!   [`crate::evolver::dump::Results::records`]): the field count must match,
//!   and a `%d` field must be a whole number (a flag 0 or 1 for a `bool`), or
//!   the read is a typed [`ProtocolError`]. Floating fields accept `nan` and
//!   `inf` (a blown-up evolution prints them); the drivers check finiteness
//!   where it matters ([`Record::all_finite`]).
//!
//! A field's expression can differ at one print site (the pressure-step
//! secant prints `400 + pk` as its failing stage): [`Printf::expr`] swaps it
//! by field name, so the format and order still come from the definition.
//! Keys that carry a number (`e1` ... `e5` of the energy route) print and
//! read under an explicit key ([`Printf::key`], `Results::records_keyed`).
//!
//! The per-level scalars of the bridge scripts are a family of one-value
//! lines `TRIMER <name>_<level> <v>` ([`LevelReport`]): the same idea, one
//! printf line per field, read back for one level.
//!
//! The generated text is part of the recorded replays (keyed on the exact
//! script) and of `fe/`: the unit tests pin each statement to its text.

use std::fmt;

use thiserror::Error;

/// Why a printed record could not be read.
#[derive(Clone, Debug, PartialEq, Error)]
pub(crate) enum ProtocolError {
    /// No line with the record's key.
    #[error("no `TRIMER {key}` line")]
    Missing { key: String },
    /// The line has another number of values than the record has fields.
    #[error("`TRIMER {key}` has {found} values, expected {expected} ({fields})")]
    Arity { key: String, expected: usize, found: usize, fields: String },
    /// A value does not fit its field's type (a `%d` field that is not a
    /// whole number, a flag other than 0 and 1).
    #[error("`TRIMER {key}` field `{field}` = {value} is not {expected}")]
    Value { key: String, field: &'static str, value: f64, expected: &'static str },
    /// A required record has a nan or infinite field (the evolution failed).
    #[error("`TRIMER {key}` has a non-finite value ({values:?}): the evolution failed")]
    NotFinite { key: String, values: Vec<f64> },
    /// A word of the line is not a number.
    #[error("`TRIMER {key}` field `{field}`: `{word}` is not a number")]
    NotANumber { key: String, field: &'static str, word: String },
    /// The line is not a `TRIMER <key> ...` line of this record.
    #[error("not a `TRIMER {key}` line: `{line}`")]
    WrongLine { key: String, line: String },
}

/// A field type of a record: how a printed number becomes the field.
pub(crate) trait FieldValue: Sized {
    /// What the type accepts, for errors ("a whole number >= 0").
    const EXPECTED: &'static str;
    fn from_printed(x: f64) -> Option<Self>;
    fn as_f64(&self) -> f64;
}

impl FieldValue for f64 {
    const EXPECTED: &'static str = "a number";
    fn from_printed(x: f64) -> Option<Self> {
        Some(x)
    }
    fn as_f64(&self) -> f64 {
        *self
    }
}

fn whole(x: f64) -> Option<f64> {
    (x.is_finite() && x >= 0.0 && x.fract() == 0.0).then_some(x)
}

impl FieldValue for u32 {
    const EXPECTED: &'static str = "a whole number >= 0";
    fn from_printed(x: f64) -> Option<Self> {
        whole(x).filter(|&x| x <= u32::MAX as f64).map(|x| x as u32)
    }
    fn as_f64(&self) -> f64 {
        *self as f64
    }
}

impl FieldValue for usize {
    const EXPECTED: &'static str = "a whole number >= 0";
    fn from_printed(x: f64) -> Option<Self> {
        whole(x).map(|x| x as usize)
    }
    fn as_f64(&self) -> f64 {
        *self as f64
    }
}

impl FieldValue for bool {
    const EXPECTED: &'static str = "a flag (0 or 1)";
    fn from_printed(x: f64) -> Option<Self> {
        if x == 0.0 {
            Some(false)
        } else if x == 1.0 {
            Some(true)
        } else {
            None
        }
    }
    fn as_f64(&self) -> f64 {
        if *self { 1.0 } else { 0.0 }
    }
}

/// One field of a record: its name, printf conversion and evolver expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Field {
    pub(crate) name: &'static str,
    pub(crate) conv: &'static str,
    pub(crate) expr: &'static str,
}

/// A record a script prints as `TRIMER <KEY> <fields...>`.
pub(crate) trait Record: Sized {
    /// The key after `TRIMER`.
    const KEY: &'static str;
    /// The fields in print order.
    const FIELDS: &'static [Field];

    /// Reads the printed values (in field order) under `key`.
    fn from_values(key: &str, values: &[f64]) -> Result<Self, ProtocolError>;

    /// The values in field order, as numbers.
    fn values(&self) -> Vec<f64>;

    /// True if no field is nan or infinite.
    fn all_finite(&self) -> bool {
        self.values().iter().all(|x| x.is_finite())
    }

    /// The evolver statement printing this record (no closing `;`).
    fn printf() -> Printf {
        Printf { key: Self::KEY.to_string(), fields: Self::FIELDS.iter().map(|f| (f.name, f.conv, f.expr.to_string())).collect() }
    }

    /// Reads one log line `TRIMER <key> <values...>` (words separated by
    /// white space), `key` being [`Record::KEY`] or an explicit one.
    fn parse_line(key: &str, line: &str) -> Result<Self, ProtocolError> {
        let mut words = line.split_whitespace();
        if words.next() != Some("TRIMER") || words.next() != Some(key) {
            return Err(ProtocolError::WrongLine { key: key.to_string(), line: line.trim().to_string() });
        }
        let mut values = Vec::new();
        for (i, w) in words.enumerate() {
            let field = Self::FIELDS.get(i).map_or("(extra)", |f| f.name);
            values.push(w.parse::<f64>().map_err(|_| ProtocolError::NotANumber { key: key.to_string(), field, word: w.to_string() })?);
        }
        Self::from_values(key, &values)
    }
}

/// An evolver `printf` statement of a record, built from its definition;
/// `Display` writes it (without the closing `;`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Printf {
    key: String,
    fields: Vec<(&'static str, &'static str, String)>,
}

impl Printf {
    /// Prints under `key` instead of the record's own (numbered keys).
    pub(crate) fn key(mut self, key: impl Into<String>) -> Self {
        self.key = key.into();
        self
    }

    /// Prints `expr` for field `name` at this site. Panics on a name the
    /// record does not have (a generator bug the unit tests catch).
    pub(crate) fn expr(mut self, name: &str, expr: impl Into<String>) -> Self {
        let f = self.fields.iter_mut().find(|f| f.0 == name).unwrap_or_else(|| panic!("record `{}` has no field `{name}`", self.key));
        f.2 = expr.into();
        self
    }
}

impl fmt::Display for Printf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "printf \"TRIMER {}", self.key)?;
        for (_, conv, _) in &self.fields {
            write!(f, " {conv}")?;
        }
        write!(f, "\\n\"")?;
        for (_, _, expr) in &self.fields {
            write!(f, ", {expr}")?;
        }
        Ok(())
    }
}

/// Declares a record: `record! { /// doc  pub(crate) struct Name = "key" {
/// /// doc  field: type = "%conv", "evolver expression"; ... } }`.
macro_rules! record {
    ($(#[$m:meta])* $vis:vis struct $name:ident = $key:literal {
        $($(#[$fm:meta])* $field:ident : $ty:ty = $conv:literal, $expr:literal;)*
    }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        $vis struct $name {
            $($(#[$fm])* pub $field: $ty,)*
        }

        impl $crate::evolver::protocol::Record for $name {
            const KEY: &'static str = $key;
            const FIELDS: &'static [$crate::evolver::protocol::Field] =
                &[$($crate::evolver::protocol::Field { name: stringify!($field), conv: $conv, expr: $expr }),*];

            fn from_values(key: &str, values: &[f64]) -> Result<Self, $crate::evolver::protocol::ProtocolError> {
                use $crate::evolver::protocol::{FieldValue, ProtocolError};
                if values.len() != Self::FIELDS.len() {
                    return Err(ProtocolError::Arity {
                        key: key.to_string(),
                        expected: Self::FIELDS.len(),
                        found: values.len(),
                        fields: Self::FIELDS.iter().map(|f| f.name).collect::<Vec<_>>().join(" "),
                    });
                }
                let mut it = values.iter().copied();
                Ok($name {
                    $($field: {
                        let x = it.next().expect("arity checked");
                        <$ty as FieldValue>::from_printed(x).ok_or_else(|| ProtocolError::Value {
                            key: key.to_string(),
                            field: stringify!($field),
                            value: x,
                            expected: <$ty as FieldValue>::EXPECTED,
                        })?
                    },)*
                })
            }

            fn values(&self) -> Vec<f64> {
                use $crate::evolver::protocol::FieldValue;
                vec![$(self.$field.as_f64()),*]
            }
        }
    };
}

/// A family of one-value lines `TRIMER <name>_<level> <value>`, printed by
/// one `printf` per field with the level from an evolver variable; see
/// [`LevelReport`].
pub(crate) trait LevelScalarSet: Sized {
    /// (name printed before `_<level>`, field, conversion, expression).
    const FIELDS: &'static [Field];
    /// Reads level `level`'s lines from `res` (each must be present).
    fn read(res: &crate::evolver::dump::Results, level: u32) -> crate::error::Result<Self>;

    /// The printf statements, one per line, each `{indent}printf "TRIMER
    /// name_%g conv\n", {level_var}, expr;`.
    fn printf_lines(indent: &str, level_var: &str) -> String {
        let mut s = String::new();
        for f in Self::FIELDS {
            s.push_str(&format!("{indent}printf \"TRIMER {}_%g {}\\n\", {level_var}, {};\n", f.name, f.conv, f.expr));
        }
        s
    }
}

/// Declares a [`LevelScalarSet`]: `level_scalars! { struct Name { field:
/// type = "printed_name", "%conv", "expression"; ... } }`.
macro_rules! level_scalars {
    ($(#[$m:meta])* $vis:vis struct $name:ident {
        $($(#[$fm:meta])* $field:ident : $ty:ty = $printed:literal, $conv:literal, $expr:literal;)*
    }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        $vis struct $name {
            $($(#[$fm])* pub $field: $ty,)*
        }

        impl $crate::evolver::protocol::LevelScalarSet for $name {
            const FIELDS: &'static [$crate::evolver::protocol::Field] =
                &[$($crate::evolver::protocol::Field { name: $printed, conv: $conv, expr: $expr }),*];

            fn read(res: &$crate::evolver::dump::Results, level: u32) -> $crate::error::Result<Self> {
                use $crate::evolver::protocol::{FieldValue, ProtocolError};
                Ok($name {
                    $($field: {
                        let key = format!("{}_{level}", $printed);
                        let x = res.get(&key)?;
                        <$ty as FieldValue>::from_printed(x).ok_or_else(|| res.protocol_error(ProtocolError::Value {
                            key,
                            field: stringify!($field),
                            value: x,
                            expected: <$ty as FieldValue>::EXPECTED,
                        }))?
                    },)*
                })
            }
        }
    };
}

record! {
    /// A continuation stage of the three-bead scripts (`report()`).
    pub(crate) struct StageLine = "stage" {
        stage: u32 = "%d", "stage";
        theta0_deg: f64 = "%.17g", "acos(ctheta)*180/pi";
        /// evolver's total energy of the whole surface.
        energy: f64 = "%.17g", "images*total_energy";
        volume: f64 = "%.17g", "images*body[1].volume";
        pressure: f64 = "%.17g", "body[1].pressure";
        min_clearance: f64 = "%.17g", "minclear";
        min_pole: f64 = "%.17g", "minpole";
        facets: usize = "%d", "facet_count";
        clock_s: f64 = "%.3f", "clock";
    }
}

record! {
    /// A failed geometry check or Newton step of the three-bead scripts: the
    /// script stops after it.
    pub(crate) struct FailLine = "fail" {
        stage: u32 = "%d", "stage";
        min_clearance: f64 = "%.17g", "minclear";
        min_pole: f64 = "%.17g", "minpole";
        volume: f64 = "%.17g", "images*body[1].volume";
    }
}

record! {
    /// A converged refinement level of the three-bead scripts (`level_out()`).
    pub(crate) struct LevelLine = "level" {
        level: u32 = "%d", "level";
        /// evolver's total energy (E - P V under a fixed pressure), whole surface.
        evolver_energy: f64 = "%.17g", "images*total_energy";
        volume: f64 = "%.17g", "images*body[1].volume";
        pressure: f64 = "%.17g", "body[1].pressure";
        min_clearance: f64 = "%.17g", "minclear";
        min_pole: f64 = "%.17g", "minpole";
        facets: usize = "%d", "facet_count";
        hessian_steps: u32 = "%d", "hsteps";
        hessian_de: f64 = "%.6g", "images*hde";
        g_after: f64 = "%.6g", "images*gafter";
        cycles: u32 = "%d", "cycles";
        converged: bool = "%d", "conv";
        guard_hits: usize = "%d", "ghits";
        clock_s: f64 = "%.3f", "clock";
    }
}

record! {
    /// One Newton volume or bead step at a fixed mesh (`settle()`).
    pub(crate) struct StepLine = "vstep" {
        stage: u32 = "%d", "stage";
        merged: u32 = "%d", "nsqueeze";
        hessian_steps: u32 = "%d", "hsteps";
        hessian_de: f64 = "%.6g", "images*hde";
        min_mirror: f64 = "%.17g", "minmirror";
    }
}

record! {
    /// The surface crossed its mirror image in a Newton step (`settle()`):
    /// the script stops after it.
    pub(crate) struct BurstLine = "burst" {
        stage: u32 = "%d", "stage";
        volume: f64 = "%.17g", "images*body[1].volume";
        /// Signed distance of the lowest free vertex from the crossed mirror.
        min_mirror: f64 = "%.17g", "minmirror";
        /// The evolver constraint number of the crossed mirror plane.
        mirror_constraint: usize = "%d", "mirrorhit";
    }
}

record! {
    /// The energy route's start state (three beads).
    pub(crate) struct EnergyStartLine = "e0" {
        energy: f64 = "%.17g", "images*total_energy";
        hessian_de: f64 = "%.6g", "images*hde";
    }
}

record! {
    /// The energy route after move k (three beads), printed as `e<k>`.
    pub(crate) struct EnergyMoveLine = "e" {
        energy: f64 = "%.17g", "images*total_energy";
        hessian_de: f64 = "%.6g", "images*hde";
        volume: f64 = "%.17g", "images*body[1].volume";
        min_clearance: f64 = "%.17g", "minclear";
    }
}

record! {
    /// A dimer Newton level (`dimer_level()`).
    pub(crate) struct DimerLevelLine = "dlevel" {
        level: u32 = "%d", "level";
        energy: f64 = "%.17g", "images*total_energy";
        volume: f64 = "%.17g", "images*body[1].volume";
        pressure: f64 = "%.17g", "body[1].pressure";
        min_clearance: f64 = "%.17g", "minclear";
        facets: usize = "%d", "facet_count";
        first_steps: u32 = "%d", "nsteps_first";
        last_steps: u32 = "%d", "nsteps";
        last_de: f64 = "%.6g", "images*hde";
        confirm_de: f64 = "%.6g", "images*gafter";
        cycles: u32 = "%d", "cycles";
        confirmed: bool = "%d", "conv";
        /// Newton missed `h_tol` (the level is not used).
        hcap: bool = "%d", "hcap";
        merges: u32 = "%d", "nmerge_level";
        neck_z: f64 = "%.17g", "neckz";
        clock_s: f64 = "%.3f", "clock";
    }
}

record! {
    /// A dimer Newton level whose Newton missed `h_tol`: the job ends.
    pub(crate) struct NewtonFailLine = "newton_fail" {
        level: u32 = "%d", "level";
    }
}

record! {
    /// One gradient-flow block of the dimer.
    pub(crate) struct DimerFlowLine = "flow" {
        energy: f64 = "%.17g", "images*total_energy";
        pressure: f64 = "%.17g", "body[1].pressure";
        min_clearance: f64 = "%.17g", "minclear";
        guard_hits: usize = "%d", "ghits";
    }
}

record! {
    /// The dimer's mirror-corner vertex (its throat meniscus) after a flow block.
    pub(crate) struct DimerSeamLine = "seam" {
        y: f64 = "%.17g", "vv.y";
    }
}

record! {
    /// One gradient-flow block of the chimera (`flow`, and `flow1` at level 1).
    pub(crate) struct ChimeraFlowLine = "flow" {
        energy: f64 = "%.17g", "images*total_energy";
        pressure: f64 = "%.17g", "body[1].pressure";
        min_clearance: f64 = "%.17g", "minclear";
        guard_hits: usize = "%d", "ghits";
        /// Smallest distance between the gap bridge's and the dimer's contact
        /// vertices on bead 2.
        cap_separation: f64 = "%.17g", "sepmin";
        leg: u32 = "%d", "leg";
    }
}

record! {
    /// A chimera vertex on both mirror planes after a flow block (`seam`,
    /// and `seam1` at level 1).
    pub(crate) struct ChimeraSeamLine = "seam" {
        id: usize = "%d", "vv.id";
        y: f64 = "%.17g", "vv.y";
        z: f64 = "%.17g", "vv.z";
    }
}

record! {
    /// A chimera vertex on both mirror planes after a continuation stage.
    pub(crate) struct StageSeamLine = "stage_seam" {
        stage: u32 = "%d", "stage";
        id: usize = "%d", "vv.id";
        y: f64 = "%.17g", "vv.y";
        z: f64 = "%.17g", "vv.z";
    }
}

level_scalars! {
    /// The scalars a bridge script prints per level (`report_level(lev)` of
    /// `templates/bridge/bridge.cmd`), whole-surface values (`images*`).
    pub(crate) struct LevelReport {
        /// evolver's total energy (E - P V under a fixed pressure).
        total_energy: f64 = "energy", "%.17g", "images*total_energy";
        volume: f64 = "volume", "%.17g", "images*body[1].volume";
        pressure: f64 = "pressure", "%.17g", "body[1].pressure";
        area: f64 = "area", "%.17g", "images*total_area";
        facets: usize = "facets", "%g", "facet_count";
        vertices: usize = "vertices", "%g", "vertex_count";
        cycles: u32 = "cycles", "%g", "cycles";
        /// The convergence cycles hit their cap.
        cycle_cap: bool = "gcap", "%g", "gcap";
        hessian_steps: u32 = "hsteps", "%g", "hsteps";
        /// Newton did not meet its tolerance.
        hessian_cap: bool = "hcap", "%g", "hcap";
        hessian_de: f64 = "hde", "%.6g", "images*hde";
        /// |dE| of the last confirming g block plus Newton.
        g_after: f64 = "gafter", "%.6g", "images*gafter";
        /// The confirmation bar `g_after` is compared with.
        g_tol: f64 = "gtol", "%.6g", "images*gtol_abs";
        clock_s: f64 = "clock", "%.6g", "clock";
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evolver::dump::parse_results;

    /// C's `%.<p>g` (as evolver's printf writes it), enough for the tests.
    fn c_g(x: f64, p: usize) -> String {
        if !x.is_finite() {
            return if x.is_nan() { "nan".into() } else if x > 0.0 { "inf".into() } else { "-inf".into() };
        }
        if x == 0.0 {
            return "0".into();
        }
        let p = p.max(1);
        let e = format!("{:.*e}", p - 1, x);
        let (mant, exp) = e.split_once('e').unwrap();
        let exp: i32 = exp.parse().unwrap();
        let strip = |s: String| if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if exp < -4 || exp >= p as i32 {
            format!("{}e{}{:02}", strip(mant.to_string()), if exp < 0 { '-' } else { '+' }, exp.abs())
        } else {
            strip(format!("{:.*}", (p as i32 - 1 - exp).max(0) as usize, x))
        }
    }

    /// What evolver prints for `conv` applied to `x`.
    fn c_printf(conv: &str, x: f64) -> String {
        match conv {
            "%d" => format!("{}", x as i64),
            "%g" => c_g(x, 6),
            "%.3f" => format!("{x:.3}"),
            "%.6g" => c_g(x, 6),
            "%.17g" => c_g(x, 17),
            other => panic!("conversion {other} not simulated"),
        }
    }

    /// Simulates evolver running `printf` with the expressions evaluating to
    /// `values` (in field order): reads the conversions back out of the
    /// generated statement, so the test checks the generated text.
    fn simulate(p: &Printf, values: &[f64]) -> String {
        let text = p.to_string();
        let fmt = text.strip_prefix("printf \"").unwrap().split_once("\\n\"").unwrap().0;
        let mut words = fmt.split(' ');
        let mut out = vec![words.next().unwrap().to_string(), words.next().unwrap().to_string()];
        for (conv, &x) in words.zip(values) {
            out.push(c_printf(conv, x));
        }
        out.join(" ")
    }

    #[test]
    fn statements_are_todays_text() {
        // The exact statements of the scripts before the protocol existed:
        // recorded replays key on them and fe/ holds them.
        assert_eq!(
            LevelLine::printf().to_string(),
            r#"printf "TRIMER level %d %.17g %.17g %.17g %.17g %.17g %d %d %.6g %.6g %d %d %d %.3f\n", level, images*total_energy, images*body[1].volume, body[1].pressure, minclear, minpole, facet_count, hsteps, images*hde, images*gafter, cycles, conv, ghits, clock"#
        );
        assert_eq!(
            StageLine::printf().to_string(),
            r#"printf "TRIMER stage %d %.17g %.17g %.17g %.17g %.17g %.17g %d %.3f\n", stage, acos(ctheta)*180/pi, images*total_energy, images*body[1].volume, body[1].pressure, minclear, minpole, facet_count, clock"#
        );
        assert_eq!(
            FailLine::printf().expr("stage", "400 + pk").to_string(),
            r#"printf "TRIMER fail %d %.17g %.17g %.17g\n", 400 + pk, minclear, minpole, images*body[1].volume"#
        );
        assert_eq!(
            EnergyMoveLine::printf().key("e3").to_string(),
            r#"printf "TRIMER e3 %.17g %.6g %.17g %.17g\n", images*total_energy, images*hde, images*body[1].volume, minclear"#
        );
        assert_eq!(
            DimerLevelLine::printf().to_string(),
            r#"printf "TRIMER dlevel %d %.17g %.17g %.17g %.17g %d %d %d %.6g %.6g %d %d %d %d %.17g %.3f\n", level, images*total_energy, images*body[1].volume, body[1].pressure, minclear, facet_count, nsteps_first, nsteps, images*hde, images*gafter, cycles, conv, hcap, nmerge_level, neckz, clock"#
        );
        assert_eq!(
            ChimeraFlowLine::printf().key("flow1").to_string(),
            r#"printf "TRIMER flow1 %.17g %.17g %.17g %d %.17g %d\n", images*total_energy, body[1].pressure, minclear, ghits, sepmin, leg"#
        );
        let lines = LevelReport::printf_lines("  ", "lev");
        assert!(lines.starts_with("  printf \"TRIMER energy_%g %.17g\\n\", lev, images*total_energy;\n"), "{lines}");
        assert!(lines.ends_with("  printf \"TRIMER clock_%g %.6g\\n\", lev, clock;\n"), "{lines}");
        assert_eq!(lines.lines().count(), 14);
    }

    #[test]
    #[should_panic(expected = "no field `volumes`")]
    fn unknown_field_override_panics() {
        let _ = FailLine::printf().expr("volumes", "x");
    }

    #[test]
    fn level_line_round_trip() {
        let want = LevelLine {
            level: 2,
            evolver_energy: 4.123_456_789_012_345,
            volume: 0.2,
            pressure: -7.25e-3,
            min_clearance: 1.5e-5,
            min_pole: 0.875,
            facets: 6144,
            hessian_steps: 3,
            hessian_de: 1.25e-13,
            g_after: 3.5e-9,
            cycles: 2,
            converged: true,
            guard_hits: 0,
            clock_s: 12.5,
        };
        let line = simulate(&LevelLine::printf(), &want.values());
        assert!(line.starts_with("TRIMER level 2 4.1234567890123452 0.20000000000000001 -0.0072500000000000004 1.5e-05 0.875 6144 3 1.25e-13 3.5e-09 2 1 0 12.500"), "{line}");
        // %.17g round-trips doubles exactly, %.6g and %.3f only what they print
        assert_eq!(LevelLine::parse_line("level", &line).unwrap(), want);
        // and through the log reader, with echoed input and other records around
        let log = format!("Enter command: {}\n{line}\nTRIMER done 1\n", LevelLine::printf());
        let res = parse_results(&log).unwrap();
        assert_eq!(res.records::<LevelLine>().unwrap(), vec![want]);
    }

    #[test]
    fn every_record_round_trips() {
        fn check<R: Record + PartialEq + fmt::Debug>(values: &[f64]) {
            let p = R::printf();
            let r = R::from_values(R::KEY, values).unwrap();
            assert_eq!(R::parse_line(R::KEY, &simulate(&p, values)).unwrap(), r);
            assert_eq!(r.values(), values);
        }
        check::<StageLine>(&[3.0, 12.5, 4.5, 0.2, -7.0, 1e-4, 0.5, 1536.0, 1.25]);
        check::<FailLine>(&[401.0, -2e-3, 0.5, 0.19]);
        check::<StepLine>(&[302.0, 1.0, 2.0, 1e-12, 0.25]);
        check::<BurstLine>(&[305.0, 0.185, -1e-3, 3.0]);
        check::<EnergyStartLine>(&[4.5, 1e-13]);
        check::<EnergyMoveLine>(&[4.5, 1e-13, 0.2, 1e-3]);
        check::<DimerLevelLine>(&[1.0, 3.5, 0.13, -5.0, 1e-4, 6144.0, 4.0, 2.0, 1e-13, 1e-10, 2.0, 1.0, 0.0, 3.0, 0.75, 40.5]);
        check::<NewtonFailLine>(&[2.0]);
        check::<DimerFlowLine>(&[3.5, -5.0, 1e-4, 0.0]);
        check::<DimerSeamLine>(&[0.875]);
        check::<ChimeraFlowLine>(&[3.5, -5.0, 1e-4, 0.0, 0.0625, 1.0]);
        check::<ChimeraSeamLine>(&[17.0, 0.5, -0.25]);
        check::<StageSeamLine>(&[4.0, 17.0, 0.5, -0.25]);
    }

    #[test]
    fn blown_up_values_parse_and_are_flagged() {
        // evolver prints nan for a diverged energy; the record reads it and says so
        let r = LevelLine::parse_line("level", "TRIMER level 0 nan 0.2 -inf 0 1 96 3 1e+30 0 1 0 0 0.5").unwrap();
        assert!(r.evolver_energy.is_nan() && !r.all_finite());
        assert!(StageLine::from_values("stage", &[1.0, 5.0, 1.0, 0.2, -1.0, 0.0, 0.5, 96.0, 0.0]).unwrap().all_finite());
    }

    #[test]
    fn malformed_lines_are_typed_errors() {
        // a missing field
        let e = LevelLine::parse_line("level", "TRIMER level 0 1 2 3 4 5 96 3 1e-13 0 1 1 0").unwrap_err();
        assert!(matches!(e, ProtocolError::Arity { expected: 14, found: 13, .. }), "{e:?}");
        assert!(e.to_string().contains("expected 14") && e.to_string().contains("clock_s"), "{e}");
        // an extra field
        assert!(matches!(FailLine::parse_line("fail", "TRIMER fail 1 0 0 0 0"), Err(ProtocolError::Arity { expected: 4, found: 5, .. })));
        // a %d field that is not a whole number, a flag that is not 0/1
        let e = LevelLine::parse_line("level", "TRIMER level 0.5 1 2 3 4 5 96 3 1e-13 0 1 1 0 0.1").unwrap_err();
        assert!(matches!(e, ProtocolError::Value { field: "level", .. }), "{e:?}");
        let e = LevelLine::parse_line("level", "TRIMER level 0 1 2 3 4 5 96 3 1e-13 0 1 2 0 0.1").unwrap_err();
        assert!(matches!(e, ProtocolError::Value { field: "converged", expected: "a flag (0 or 1)", .. }), "{e:?}");
        assert!(matches!(BurstLine::parse_line("burst", "TRIMER burst 3 0.1 -1e-3 nan"), Err(ProtocolError::Value { field: "mirror_constraint", .. })));
        // a word that is not a number, a line of another record
        assert!(matches!(FailLine::parse_line("fail", "TRIMER fail 1 x 0 0"), Err(ProtocolError::NotANumber { field: "min_clearance", .. })));
        assert!(matches!(FailLine::parse_line("fail", "TRIMER stage 1 0 0 0"), Err(ProtocolError::WrongLine { .. })));
        // through the log reader: a typed record error becomes a Parse error quoting the log
        let res = parse_results("TRIMER fail 1 0 0\nTRIMER done 1\n").unwrap();
        let e = res.records::<FailLine>().unwrap_err().to_string();
        assert!(e.contains("`TRIMER fail` has 3 values, expected 4") && e.contains("TRIMER done 1"), "{e}");
        assert!(res.last::<BurstLine>().unwrap().is_none());
        assert!(res.require_last::<LevelLine>().unwrap_err().to_string().contains("no `TRIMER level` line"));
    }

    #[test]
    fn level_scalars_read_one_level() {
        let v = [4.5, 0.2, -7.0, 12.0, 1536.0, 800.0, 2.0, 0.0, 3.0, 1.0, 1e-13, 2e-9, 4e-9, 3.25];
        let mut log = String::new();
        for (lev, scale) in [(0u32, 2.0), (1, 1.0)] {
            for (f, x) in LevelReport::FIELDS.iter().zip(v) {
                let x = if f.conv == "%g" { x } else { x * scale };
                log.push_str(&format!("TRIMER {}_{lev} {}\n", f.name, c_printf(f.conv, x)));
            }
        }
        let res = parse_results(&log).unwrap();
        let l1 = LevelReport::read(&res, 1).unwrap();
        assert_eq!((l1.total_energy, l1.facets, l1.cycle_cap, l1.hessian_cap, l1.clock_s), (4.5, 1536, false, true, 3.25));
        assert_eq!(LevelReport::read(&res, 0).unwrap().volume, 0.4);
        assert!(LevelReport::read(&res, 2).unwrap_err().to_string().contains("TRIMER energy_2"));
        let bad = parse_results(&log.replace("TRIMER gcap_1 0", "TRIMER gcap_1 0.5")).unwrap();
        assert!(LevelReport::read(&bad, 1).unwrap_err().to_string().contains("`TRIMER gcap_1` field `cycle_cap` = 0.5 is not a flag"));
    }
}
