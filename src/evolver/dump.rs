//! Parsing evolver output: the labelled `TRIMER key value...` result lines a
//! command script prints, and evolver's dump files into a [`crate::mesh::Mesh`].
//!
//! Result lines: a command script prints `printf "TRIMER energy %.17g\n", ...`
//! (the typed records and their statements are in [`crate::evolver::protocol`]);
//! every log line whose first word is `TRIMER` is `TRIMER <key> <number>...`.
//! Echoed input (`Enter command: printf "TRIMER ..."`) never starts with the
//! word, so it is not mistaken for a result.
//!
//! Dump files (evolver's `dump "file"` command, format as written by Surface
//! Evolver 2.70, checked against real dumps in `tests/data/`): a header (model,
//! parameters, constraint definitions: skipped, except that the LAGRANGE model,
//! string model and other space dimensions are rejected), then the element
//! sections `vertices`, `edges`, `faces`, `bodies`, each line `id data
//! attributes...`, with `/* ... */` and `//` comments and `\` continuation lines,
//! ended by `read` (after which come commands, ignored). Attributes the mesh does
//! not carry (`original`, `color`, `density`, user attributes such as
//! `vmark 0` or `fmark {0,0}`) are skipped. In the QUADRATIC model the edge
//! midpoint vertices are kept as vertices but edges stay straight (tail-head).
//! A dump without the final `read` line is reported as truncated.

use std::collections::HashMap;

use nalgebra::Point3;

use crate::error::{Result, TrimerError, log_tail};
use crate::evolver::protocol::{ProtocolError, Record};
use crate::mesh::{Body, Edge, Facet, Mesh, OrientedEdge, Vertex};

/// Lines of the log (or dump) quoted by parse errors.
const TAIL: usize = 30;

/// The `TRIMER key values...` lines of one log, in order of appearance.
#[derive(Clone, Debug, Default)]
pub struct Results {
    entries: Vec<(String, Vec<f64>)>,
    log_tail: String,
}

impl Results {
    fn missing(&self, what: String) -> TrimerError {
        TrimerError::Parse { what, log_tail: self.log_tail.clone() }
    }

    /// The values of the last `TRIMER key ...` line; a missing key, or a
    /// non-finite value (nan, inf: the evolution blew up), is a `Parse` error
    /// quoting the log tail.
    pub(crate) fn get_all(&self, key: &str) -> Result<&[f64]> {
        let v = self
            .entries
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| self.missing(format!("no `TRIMER {key}` result line in the evolver log")))?;
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.missing(format!("result `TRIMER {key}` is not finite ({x}): the evolution failed")));
        }
        Ok(v)
    }

    /// The single value of the last `TRIMER key x` line (error if missing,
    /// non-finite, or if the line has no value or more than one).
    pub fn get(&self, key: &str) -> Result<f64> {
        match self.get_all(key)? {
            [x] => Ok(*x),
            v => Err(self.missing(format!("result `TRIMER {key}` has {} values, expected one", v.len()))),
        }
    }

    /// The value of `key` if present (None if missing), erroring only on a
    /// present but unusable (non-finite or multi-valued) line. Read by the tests.
    #[cfg(test)]
    pub(crate) fn get_opt(&self, key: &str) -> Result<Option<f64>> {
        if self.contains(key) { self.get(key).map(Some) } else { Ok(None) }
    }

    /// Every `TRIMER key ...` line's values, in log order (e.g. one per
    /// refinement level). Values are not checked for finiteness here.
    pub(crate) fn series<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a [f64]> + 'a {
        self.entries.iter().filter(move |(k, _)| k == key).map(|(_, v)| v.as_slice())
    }

    /// True if at least one `TRIMER key` line was printed. Read by the tests.
    #[cfg(test)]
    pub(crate) fn contains(&self, key: &str) -> bool {
        self.entries.iter().any(|(k, _)| k == key)
    }

    /// A protocol error as a `Parse` error quoting this log's tail.
    pub(crate) fn protocol_error(&self, e: ProtocolError) -> TrimerError {
        self.missing(e.to_string())
    }

    /// Every line of record `R` (under its own key), in log order.
    pub(crate) fn records<R: Record>(&self) -> Result<Vec<R>> {
        self.records_keyed(R::KEY)
    }

    /// Every line of record `R` printed under `key` (numbered keys such as
    /// `e3`, or one record printed under two keys such as `flow1`).
    pub(crate) fn records_keyed<R: Record>(&self, key: &str) -> Result<Vec<R>> {
        self.series(key).map(|v| R::from_values(key, v).map_err(|e| self.protocol_error(e))).collect()
    }

    /// The last line of record `R`, if any.
    pub(crate) fn last<R: Record>(&self) -> Result<Option<R>> {
        Ok(self.records::<R>()?.pop())
    }

    /// The first line of record `R`, if any.
    pub(crate) fn first<R: Record>(&self) -> Result<Option<R>> {
        Ok(self.records::<R>()?.into_iter().next())
    }

    /// The last line of record `R` printed under `key`; missing, or a nan or
    /// infinite field (the evolution failed), is an error.
    pub(crate) fn require_last_keyed<R: Record>(&self, key: &str) -> Result<R> {
        let r = self.records_keyed::<R>(key)?.pop().ok_or_else(|| self.protocol_error(ProtocolError::Missing { key: key.to_string() }))?;
        if !r.all_finite() {
            return Err(self.protocol_error(ProtocolError::NotFinite { key: key.to_string(), values: r.values() }));
        }
        Ok(r)
    }

    /// The last line of record `R`; missing or non-finite is an error.
    pub(crate) fn require_last<R: Record>(&self) -> Result<R> {
        self.require_last_keyed(R::KEY)
    }

    /// All keys, in order of first appearance. Read by the tests.
    #[cfg(test)]
    pub(crate) fn keys(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for (k, _) in &self.entries {
            if !out.contains(&k.as_str()) {
                out.push(k);
            }
        }
        out
    }
}

/// Collects the `TRIMER <key> <number>...` lines of a log. A `TRIMER` line
/// without a key, or with a value that is not a number, is a `Parse` error
/// quoting the log tail (a missing key shows up later, in [`Results::get`]).
pub fn parse_results(log: &str) -> Result<Results> {
    let tail = log_tail(log, TAIL);
    let mut entries = Vec::new();
    for (n, line) in log.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("TRIMER") {
            continue;
        }
        let bad = |why: String| TrimerError::Parse {
            what: format!("log line {}: {why}: `{}`", n + 1, line.trim()),
            log_tail: tail.clone(),
        };
        let key = words.next().ok_or_else(|| bad("result line without a key".into()))?;
        let values = words
            .map(|w| w.parse::<f64>().map_err(|_| bad(format!("value `{w}` of `{key}` is not a number"))))
            .collect::<Result<Vec<f64>>>()?;
        entries.push((key.to_string(), values));
    }
    Ok(Results { entries, log_tail: tail })
}

/// One token of a logical dump line.
#[derive(Clone, Debug, PartialEq)]
enum Tok<'a> {
    Word(&'a str),
    /// The text inside a `/* ... */` comment (bodies carry `/*actual: V*/`).
    Comment(&'a str),
}

/// A logical line: continuation lines joined, `//` comments dropped.
struct Line<'a> {
    /// 1-based physical line number where it starts.
    number: usize,
    toks: Vec<Tok<'a>>,
}

/// Splits a dump into logical lines of tokens. An unterminated `/*` comment
/// is an error (a truncated file).
fn lex(text: &str) -> std::result::Result<Vec<Line<'_>>, (usize, String)> {
    let b = text.as_bytes();
    let mut lines = Vec::new();
    let mut cur = Line { number: 1, toks: Vec::new() };
    let mut physical = 1usize;
    let mut i = 0usize;
    let is_space = |c: u8| c == b' ' || c == b'\t' || c == b'\r';
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            physical += 1;
            let done = std::mem::replace(&mut cur, Line { number: physical, toks: Vec::new() });
            if !done.toks.is_empty() {
                lines.push(done);
            }
            i += 1;
        } else if is_space(c) {
            i += 1;
        } else if c == b'/' && b.get(i + 1) == Some(&b'*') {
            let start = i + 2;
            let Some(len) = text[start..].find("*/") else {
                return Err((physical, "unterminated /* comment (truncated file?)".into()));
            };
            let inner = &text[start..start + len];
            physical += inner.matches('\n').count();
            cur.toks.push(Tok::Comment(inner.trim()));
            i = start + len + 2;
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'\\' && {
            let mut j = i + 1;
            while j < b.len() && is_space(b[j]) {
                j += 1;
            }
            j >= b.len() || b[j] == b'\n'
        } {
            // Continuation: skip to after the newline, keep the logical line open.
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            i += 1;
            physical += 1;
        } else {
            let start = i;
            while i < b.len() && !is_space(b[i]) && b[i] != b'\n' && !(b[i] == b'/' && matches!(b.get(i + 1), Some(b'*') | Some(b'/'))) {
                i += 1;
            }
            cur.toks.push(Tok::Word(&text[start..i]));
        }
    }
    if !cur.toks.is_empty() {
        lines.push(cur);
    }
    Ok(lines)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Section {
    Header,
    Vertices,
    Edges,
    Faces,
    Bodies,
}

fn section_of(word: &str) -> Option<Section> {
    match word.to_ascii_lowercase().as_str() {
        "vertices" => Some(Section::Vertices),
        "edges" => Some(Section::Edges),
        "faces" | "facets" => Some(Section::Faces),
        "bodies" => Some(Section::Bodies),
        _ => None,
    }
}

/// Error context: the offending line and its neighbours from the dump.
fn context(text: &str, line: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return "(dump is empty)".into();
    }
    let lo = line.saturating_sub(3).max(1);
    let hi = (line + 2).min(lines.len());
    let mut out = format!("(dump lines {lo}-{hi})");
    for n in lo..=hi {
        out.push_str(&format!("\n{n:>6}: {}", lines[n - 1]));
    }
    out
}

struct Parser<'a> {
    text: &'a str,
}

impl<'a> Parser<'a> {
    fn err(&self, line: usize, what: impl Into<String>) -> TrimerError {
        TrimerError::Parse { what: format!("dump line {line}: {}", what.into()), log_tail: context(self.text, line) }
    }

    fn err_end(&self, what: impl Into<String>) -> TrimerError {
        TrimerError::Parse { what: format!("dump: {}", what.into()), log_tail: log_tail(self.text, 10) }
    }
}

fn word<'a>(t: &Tok<'a>) -> Option<&'a str> {
    match t {
        Tok::Word(w) => Some(w),
        Tok::Comment(_) => None,
    }
}

fn parse_id(s: &str) -> Option<usize> {
    s.parse::<usize>().ok().filter(|&n| n > 0)
}

fn parse_signed(s: &str) -> Option<(usize, bool)> {
    match s.strip_prefix('-') {
        Some(rest) => parse_id(rest).map(|n| (n, true)),
        None => parse_id(s.strip_prefix('+').unwrap_or(s)).map(|n| (n, false)),
    }
}

/// Reads the constraint list after a `constraints` keyword at `toks[*i]`
/// (numbers separated by spaces or commas), advancing `*i` past it.
fn constraint_list(toks: &[Tok<'_>], i: &mut usize) -> Vec<usize> {
    let mut out = Vec::new();
    while let Some(w) = toks.get(*i).and_then(word) {
        let parts: Vec<&str> = w.split(',').filter(|p| !p.is_empty()).collect();
        if parts.is_empty() || !parts.iter().all(|p| parse_id(p).is_some()) {
            break;
        }
        out.extend(parts.iter().filter_map(|p| parse_id(p)));
        *i += 1;
    }
    out
}

/// Parses an evolver dump into a [`Mesh`]. Errors (`Parse`, quoting the
/// offending lines) for: a truncated file (no `read` after the elements, an
/// unterminated comment), a malformed or non-finite number, an element that
/// refers to a missing one, a duplicate id, a facet that is not a closed
/// triangle, and models this crate does not handle (LAGRANGE, string model,
/// space dimension other than 3).
pub fn parse_dump(text: &str) -> Result<Mesh> {
    parse_fe(text, true)
}

/// Parses a datafile this crate generated (the start surfaces of
/// [`crate::evolver::trimer::build_job`] and the other datafile writers):
/// the same `.fe` syntax as a dump, but its element sections end the file
/// (the commands come in the `.cmd` script), so no `read` line is expected.
/// All other checks are [`parse_dump`]'s.
pub fn parse_datafile(text: &str) -> Result<Mesh> {
    parse_fe(text, false)
}

fn parse_fe(text: &str, expect_read: bool) -> Result<Mesh> {
    let p = Parser { text };
    let lines = lex(text).map_err(|(n, why)| p.err(n, why))?;
    let mut mesh = Mesh::default();
    let mut vid: HashMap<usize, usize> = HashMap::new();
    let mut eid: HashMap<usize, usize> = HashMap::new();
    let mut fid: HashMap<usize, usize> = HashMap::new();
    let mut bid: HashMap<usize, usize> = HashMap::new();
    let mut section = Section::Header;
    let mut seen_read = false;
    let mut seen_elements = false;

    for line in &lines {
        let n = line.number;
        let toks = &line.toks;
        let Some(first) = toks.first().and_then(word) else { continue };
        if let Some(s) = section_of(first) {
            if s < section || (s == section && section != Section::Header) {
                return Err(p.err(n, format!("section `{first}` out of order")));
            }
            section = s;
            seen_elements = true;
            continue;
        }
        if first.eq_ignore_ascii_case("read") {
            if seen_elements {
                seen_read = true;
                break;
            }
            continue;
        }
        match section {
            Section::Header => {
                let up = first.to_ascii_uppercase();
                match up.as_str() {
                    "LAGRANGE" | "LAGRANGE_ORDER" => {
                        return Err(p.err(n, "LAGRANGE model dumps are not supported (use linear or quadratic)"));
                    }
                    "STRING" => return Err(p.err(n, "string-model dumps are not supported (need a soapfilm surface)")),
                    "SPACE_DIMENSION" => {
                        let d = toks.get(1).and_then(word).unwrap_or("");
                        if d != "3" {
                            return Err(p.err(n, format!("space dimension {d} is not supported (need 3)")));
                        }
                    }
                    "TORUS" | "TORUS_FILLED" | "SYMMETRY_GROUP" => {
                        return Err(p.err(n, format!("{first} dumps (wrapped edges) are not supported")));
                    }
                    _ => {}
                }
            }
            Section::Vertices => {
                let id = parse_id(first).ok_or_else(|| p.err(n, format!("expected a vertex number, found `{first}`")))?;
                let mut pos = [0.0; 3];
                for (k, x) in pos.iter_mut().enumerate() {
                    let w = toks.get(1 + k).and_then(word).ok_or_else(|| p.err(n, format!("vertex {id}: missing coordinate {}", k + 1)))?;
                    *x = w.parse::<f64>().map_err(|_| p.err(n, format!("vertex {id}: coordinate `{w}` is not a number")))?;
                    if !x.is_finite() {
                        return Err(p.err(n, format!("vertex {id}: coordinate {w} is not finite (the evolution blew up)")));
                    }
                }
                let mut v = Vertex { id, pos: Point3::from(pos), constraints: Vec::new(), fixed: false };
                let mut i = 4;
                while i < toks.len() {
                    let w = word(&toks[i]).unwrap_or("");
                    i += 1;
                    match w.to_ascii_lowercase().as_str() {
                        "constraints" | "constraint" => v.constraints.extend(constraint_list(toks, &mut i)),
                        "fixed" => v.fixed = true,
                        _ => {}
                    }
                }
                if vid.insert(id, mesh.vertices.len()).is_some() {
                    return Err(p.err(n, format!("vertex {id} defined twice")));
                }
                mesh.vertices.push(v);
            }
            Section::Edges => {
                let id = parse_id(first).ok_or_else(|| p.err(n, format!("expected an edge number, found `{first}`")))?;
                let mut ends = [0usize; 2];
                for (k, end) in ends.iter_mut().enumerate() {
                    let w = toks.get(1 + k).and_then(word).ok_or_else(|| p.err(n, format!("edge {id}: missing end vertex")))?;
                    let v = parse_id(w).ok_or_else(|| p.err(n, format!("edge {id}: end vertex `{w}` is not a vertex number")))?;
                    *end = *vid.get(&v).ok_or_else(|| p.err(n, format!("edge {id}: vertex {v} is not defined")))?;
                }
                let mut e = Edge { id, v: ends, constraints: Vec::new(), fixed: false };
                let mut i = 3;
                while i < toks.len() {
                    let w = word(&toks[i]).unwrap_or("");
                    i += 1;
                    match w.to_ascii_lowercase().as_str() {
                        "constraints" | "constraint" => e.constraints.extend(constraint_list(toks, &mut i)),
                        "fixed" => e.fixed = true,
                        _ => {}
                    }
                }
                if eid.insert(id, mesh.edges.len()).is_some() {
                    return Err(p.err(n, format!("edge {id} defined twice")));
                }
                mesh.edges.push(e);
            }
            Section::Faces => {
                let id = parse_id(first).ok_or_else(|| p.err(n, format!("expected a facet number, found `{first}`")))?;
                let mut edges = Vec::new();
                let mut i = 1;
                while let Some((e, reversed)) = toks.get(i).and_then(word).and_then(parse_signed) {
                    let edge = *eid.get(&e).ok_or_else(|| p.err(n, format!("facet {id}: edge {e} is not defined")))?;
                    edges.push(OrientedEdge { edge, reversed });
                    i += 1;
                }
                if edges.len() != 3 {
                    return Err(p.err(n, format!("facet {id} has {} edges; only triangulated surfaces are supported", edges.len())));
                }
                let f = Facet { id, edges, constraints: Vec::new() };
                for k in 0..3 {
                    let head = mesh.oriented_ends(f.edges[k])[1];
                    let tail = mesh.oriented_ends(f.edges[(k + 1) % 3])[0];
                    if head != tail {
                        return Err(p.err(n, format!("facet {id}: its edges do not form a closed loop")));
                    }
                }
                let mut f = f;
                while i < toks.len() {
                    let w = word(&toks[i]).unwrap_or("");
                    i += 1;
                    if matches!(w.to_ascii_lowercase().as_str(), "constraints" | "constraint") {
                        f.constraints.extend(constraint_list(toks, &mut i));
                    }
                }
                if fid.insert(id, mesh.facets.len()).is_some() {
                    return Err(p.err(n, format!("facet {id} defined twice")));
                }
                mesh.facets.push(f);
            }
            Section::Bodies => {
                let id = parse_id(first).ok_or_else(|| p.err(n, format!("expected a body number, found `{first}`")))?;
                let mut body = Body { id, facets: Vec::new(), target_volume: None, volume: None, pressure: None };
                let mut i = 1;
                while let Some((f, reversed)) = toks.get(i).and_then(word).and_then(parse_signed) {
                    let fi = *fid.get(&f).ok_or_else(|| p.err(n, format!("body {id}: facet {f} is not defined")))?;
                    body.facets.push((fi, reversed));
                    i += 1;
                }
                let number = |i: usize, what: &str| -> Result<f64> {
                    let w = toks.get(i).and_then(word).ok_or_else(|| p.err(n, format!("body {id}: `{what}` without a value")))?;
                    let x = w.parse::<f64>().map_err(|_| p.err(n, format!("body {id}: {what} `{w}` is not a number")))?;
                    if x.is_finite() { Ok(x) } else { Err(p.err(n, format!("body {id}: {what} {w} is not finite"))) }
                };
                while i < toks.len() {
                    match &toks[i] {
                        Tok::Comment(c) => {
                            if let Some(rest) = c.strip_prefix("actual:") {
                                let x = rest.trim().parse::<f64>().map_err(|_| p.err(n, format!("body {id}: actual volume `{rest}` is not a number")))?;
                                body.volume = Some(x);
                            }
                            i += 1;
                        }
                        Tok::Word(w) => {
                            match w.to_ascii_lowercase().as_str() {
                                "volume" => {
                                    body.target_volume = Some(number(i + 1, "volume")?);
                                    i += 1;
                                }
                                "pressure" | "lagrange_multiplier" => {
                                    body.pressure = Some(number(i + 1, w)?);
                                    i += 1;
                                }
                                _ => {}
                            }
                            i += 1;
                        }
                    }
                }
                if bid.insert(id, mesh.bodies.len()).is_some() {
                    return Err(p.err(n, format!("body {id} defined twice")));
                }
                mesh.bodies.push(body);
            }
        }
    }
    if !seen_elements {
        return Err(p.err_end("no `vertices`/`edges`/`faces` sections: not an evolver dump"));
    }
    if expect_read && !seen_read {
        return Err(p.err_end("no `read` line after the element sections: the dump is truncated"));
    }
    if mesh.vertices.is_empty() || mesh.facets.is_empty() {
        return Err(p.err_end("the dump has no vertices or no facets"));
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_lines() {
        let log = "Enter command: printf \"TRIMER energy %.17g\\n\", e\nTRIMER energy 1.5\nTRIMER body 0.1 -2\nTRIMER energy 2.5\nTRIMER bad nan\n";
        let r = parse_results(log).unwrap();
        assert_eq!(r.get("energy").unwrap(), 2.5);
        assert_eq!(r.series("energy").map(|v| v[0]).collect::<Vec<_>>(), vec![1.5, 2.5]);
        assert_eq!(r.get_all("body").unwrap(), &[0.1, -2.0]);
        assert!(r.get("body").is_err());
        let e = r.get("pressure").unwrap_err().to_string();
        assert!(e.contains("TRIMER pressure") && e.contains("TRIMER bad nan"), "{e}");
        assert!(r.get("bad").unwrap_err().to_string().contains("not finite"));
        assert_eq!(r.get_opt("pressure").unwrap(), None);
        assert_eq!(r.keys(), vec!["energy", "body", "bad"]);
        assert!(parse_results("TRIMER energy 1.0x\n").is_err());
        assert!(parse_results("TRIMER\n").is_err());
    }

    #[test]
    fn lexer_handles_comments_and_continuations() {
        let t = "a b /* c\nd */ e\n// whole line\nf \\\n g // tail\nh/*x*/i\n";
        let l = lex(t).unwrap();
        let words: Vec<Vec<Tok>> = l.into_iter().map(|l| l.toks).collect();
        assert_eq!(words[0], vec![Tok::Word("a"), Tok::Word("b"), Tok::Comment("c\nd"), Tok::Word("e")]);
        assert_eq!(words[1], vec![Tok::Word("f"), Tok::Word("g")]);
        assert_eq!(words[2], vec![Tok::Word("h"), Tok::Comment("x"), Tok::Word("i")]);
        assert!(lex("a /* never closed").is_err());
    }
}
