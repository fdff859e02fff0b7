//! `trimer plot`: line plots of trimer's tables as SVG, with the plotters crate.
//!
//! Owns:
//! - reading a table ([`read_table`]): a CSV file (sweep files, whose first
//!   line `# trimer-sweep {...}` names the swept parameter; `trimer table`
//!   files; any CSV with a header line; other `#` lines skipped), or the text
//!   tables `trimer bench` prints ([`read_bench`]: one table per `## scene`
//!   section, whitespace-separated columns under a header line that starts
//!   with `level`; a repeated column name gets a suffix, `err`, `err.1`);
//! - the units of the columns a user plots ([`unit()`]: F in gamma R, P in
//!   gamma/R, E in gamma R^2, V in R^3, gaps in R, times in s, errors
//!   relative), on the axis labels;
//! - the plot ([`plot_svg`]): one line per y column (and per sweep leg and
//!   per bench section), a legend, the decay events of a sweep file marked
//!   with a cross and their kind, optional log axes;
//! - [`PlotFile`]: the output, checked (`.svg` or `.png`, a writable
//!   directory) before any work and written whole or not at all;
//! - [`plot_image`]: the same chart calls on plotters' SVG backend or on its
//!   bitmap backend, encoded as PNG, at a chosen size ([`PLOT_SIZE`] by
//!   default); the font is embedded ([`crate::image`]), so a PNG needs
//!   nothing at run time.

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::durable::AtomicFile;
use crate::error::{Result, TrimerError};
use crate::image::{draw_png, register_font, ImageFormat};

/// The plot's size in pixels unless one is given (`trimer plot --size`).
pub const PLOT_SIZE: (u32, u32) = (900, 560);

/// One table: column names and text cells, with a name when it is one of
/// several (a bench section).
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub name: Option<String>,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// A sweep file's swept parameter (`gap`, `volume`, `pressure`): the unit of `param`.
    pub sweep_param: Option<String>,
}

impl Table {
    fn index(&self, col: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == col)
    }

    /// The numbers of a column, row by row (None: empty or not a number).
    fn numbers(&self, i: usize) -> Vec<Option<f64>> {
        self.rows.iter().map(|r| r.get(i).and_then(|c| c.trim().parse::<f64>().ok()).filter(|x| x.is_finite())).collect()
    }

    fn text(&self, row: usize, col: &str) -> Option<&str> {
        self.index(col).and_then(|i| self.rows[row].get(i)).map(String::as_str)
    }
}

/// The unit of a column, for its axis label (None: a count or a label).
pub fn unit(col: &str, sweep_param: Option<&str>) -> Option<&'static str> {
    let c = col.split('.').next().unwrap_or(col);
    let lower = c.to_ascii_lowercase();
    if c == "param" {
        return sweep_param.and_then(|p| unit(p, None));
    }
    if lower.contains("err") || lower.contains("claim") || lower == "de/e" {
        return Some("relative");
    }
    if lower.ends_with("_deg") || lower.starts_with("theta") || lower == "th" {
        return Some("deg");
    }
    if lower.ends_with("_s") || lower == "time" || lower == "wall" {
        return Some("s");
    }
    match lower.as_str() {
        "gap" | "gaps" | "s" | "s12" | "s13" | "s23" | "d" | "h" | "neck_radius" | "contact_radius" | "rupture_gap" | "last_stable" | "first_failed" | "refined_stable" | "refined_failed" => Some("R"),
        "volume" | "v" => Some("R^3"),
        "pressure" | "p" => Some("gamma/R"),
        "energy" | "e" => Some("gamma R^2"),
        _ if c.starts_with('F') && c[1..].chars().next().is_some_and(|d| d.is_ascii_digit()) => Some("gamma R"),
        _ => None,
    }
}

/// An axis label: the columns and their unit (`F12, F13 [gamma R]`; mixed
/// units each after its column).
fn axis_label(cols: &[String], sweep_param: Option<&str>) -> String {
    let named = |c: &String| if c == "param" { sweep_param.map_or("param".to_string(), |p| format!("param ({p})")) } else { c.clone() };
    let units: Vec<Option<&str>> = cols.iter().map(|c| unit(c, sweep_param)).collect();
    if units.windows(2).all(|w| w[0] == w[1]) {
        let names: Vec<String> = cols.iter().map(named).collect();
        match units.first().copied().flatten() {
            Some(u) => format!("{} [{u}]", names.join(", ")),
            None => names.join(", "),
        }
    } else {
        cols.iter().zip(&units).map(|(c, u)| u.map_or(named(c), |u| format!("{} [{u}]", named(c)))).collect::<Vec<_>>().join(", ")
    }
}

/// Reads the table(s) of `path`: a CSV file, or `trimer bench` text.
pub fn read_table(path: &Path) -> Result<Vec<Table>> {
    let text = std::fs::read_to_string(path).map_err(|e| TrimerError::io(path, e))?;
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if first.starts_with("trimer bench") || (first.starts_with('#') && !first.starts_with("# trimer-sweep")) && text.contains("\n## ") {
        let t = read_bench(&text);
        if t.is_empty() {
            return Err(TrimerError::invalid("csv", path.display(), "holds no table (a trimer bench text without a `level ...` header line)"));
        }
        return Ok(t);
    }
    read_csv(path, &text).map(|t| vec![t])
}

fn read_csv(path: &Path, text: &str) -> Result<Table> {
    let sweep_param = text.lines().next().and_then(|l| l.strip_prefix("# trimer-sweep ")).and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok()).and_then(|v| v["param"].as_str().map(str::to_string));
    let body: String = text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    let mut r = csv::ReaderBuilder::new().flexible(true).from_reader(body.as_bytes());
    let bad = |e: csv::Error| TrimerError::invalid("csv", path.display(), format!("is not a CSV table: {e}"));
    let columns: Vec<String> = r.headers().map_err(bad)?.iter().map(|h| h.trim().to_string()).collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        rows.push(rec.map_err(bad)?.iter().map(str::to_string).collect());
    }
    if columns.is_empty() || rows.is_empty() {
        return Err(TrimerError::invalid("csv", path.display(), "holds no rows"));
    }
    Ok(Table { name: None, columns: dedup(columns), rows, sweep_param })
}

/// Repeated names get `.1`, `.2`, ... (the second `err` is `err.1`).
fn dedup(cols: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for c in cols {
        let n = out.iter().filter(|o| o.split('.').next() == Some(c.as_str())).count();
        out.push(if n == 0 { c } else { format!("{c}.{n}") });
    }
    out
}

/// The tables of a `trimer bench` text: under each `## title` (and each
/// `(a) ...` sub-title line), a header line starting with `level` and the
/// rows that follow it with as many fields.
pub fn read_bench(text: &str) -> Vec<Table> {
    let mut tables: Vec<Table> = Vec::new();
    let (mut section, mut sub) = (String::new(), String::new());
    let mut current: Option<Table> = None;
    for line in text.lines() {
        let t = line.trim();
        let fields: Vec<&str> = t.split_whitespace().collect();
        if let Some(cur) = current.as_mut() {
            if !fields.is_empty() && fields.len() == cur.columns.len() && fields[0].parse::<f64>().is_ok() {
                cur.rows.push(fields.iter().map(|s| s.to_string()).collect());
                continue;
            }
            tables.extend(current.take().filter(|c| !c.rows.is_empty()));
        }
        if let Some(s) = t.strip_prefix("## ") {
            section = s.split(':').next().unwrap_or(s).trim().to_string();
            sub.clear();
        } else if t.starts_with('(') {
            sub = t.split(')').next().map(|s| format!("{s})")).unwrap_or_default();
        } else if fields.first() == Some(&"level") {
            let name = [section.as_str(), sub.as_str()].iter().filter(|s| !s.is_empty()).copied().collect::<Vec<_>>().join(" ");
            current = Some(Table { name: Some(name), columns: dedup(fields.iter().map(|s| s.to_string()).collect()), rows: Vec::new(), sweep_param: None });
        }
    }
    tables.extend(current.filter(|c| !c.rows.is_empty()));
    tables
}

/// What to plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSpec {
    pub x: String,
    pub y: Vec<String>,
    pub log_x: bool,
    pub log_y: bool,
    pub title: Option<String>,
}

/// The plot's output file: `.svg` or `.png` (field `field` in the error),
/// its directory writable; checked when created (before any work), replaced
/// only when the plot is complete.
pub struct PlotFile {
    file: AtomicFile,
    format: ImageFormat,
}

impl PlotFile {
    /// `create_as("out", path)`.
    pub fn create(path: impl AsRef<Path>) -> Result<PlotFile> {
        PlotFile::create_as("out", path)
    }

    /// The file `path`, its format from the extension; `field` names the
    /// option in the error (`out`, `plot`).
    pub fn create_as(field: &str, path: impl AsRef<Path>) -> Result<PlotFile> {
        let path = path.as_ref();
        let format = ImageFormat::from_path(field, path)?;
        Ok(PlotFile { file: AtomicFile::create(path)?, format })
    }

    pub fn path(&self) -> PathBuf {
        self.file.path().to_path_buf()
    }

    pub fn format(&self) -> ImageFormat {
        self.format
    }

    /// Writes the picture (SVG text or PNG bytes) and moves it into place.
    pub fn finish(mut self, image: &[u8]) -> Result<PathBuf> {
        let path = self.path();
        self.file.writer().write_all(image).map_err(|e| TrimerError::io(&path, e))?;
        self.file.commit()?;
        Ok(path)
    }
}

/// One drawn line: its legend and points.
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
}

/// A marked decay event: where, and its kind.
struct Mark {
    at: (f64, f64),
    label: String,
}

/// Checks that every column of `spec` is in every table (else an error
/// naming the column and listing the available ones) and has numbers.
fn check_columns(tables: &[Table], spec: &PlotSpec) -> Result<()> {
    for t in tables {
        for (field, col) in std::iter::once(("x", &spec.x)).chain(spec.y.iter().map(|c| ("y", c))) {
            let Some(i) = t.index(col) else {
                let within = t.name.as_ref().map_or(String::new(), |n| format!(" of table `{n}`"));
                return Err(TrimerError::invalid(field, col, format!("no such column{within}; the columns are: {}", t.columns.join(", "))));
            };
            if t.numbers(i).iter().all(Option::is_none) {
                return Err(TrimerError::invalid(field, col, "this column holds no numbers"));
            }
        }
    }
    if spec.y.is_empty() {
        return Err(TrimerError::invalid("y", "", "give at least one column"));
    }
    Ok(())
}

/// What a plot draws, on either backend.
struct Prepared {
    lines: Vec<Line>,
    marks: Vec<Mark>,
    x: (f64, f64),
    y: (f64, f64),
    labels: (String, String),
}

/// The lines, marks, ranges and axis labels of `spec`'s columns of `tables`.
fn prepare(tables: &[Table], spec: &PlotSpec) -> Result<Prepared> {
    check_columns(tables, spec)?;
    let keep = |x: f64, log: bool| !log || x > 0.0;
    let mut lines = Vec::new();
    let mut marks = Vec::new();
    for t in tables {
        let xi = t.index(&spec.x).expect("checked");
        let xs = t.numbers(xi);
        let sweep = t.index("kind").is_some() && t.index("leg").is_some();
        for y in &spec.y {
            let ys = t.numbers(t.index(y).expect("checked"));
            // a sweep's legs are separate lines (hysteresis); events are marks
            let groups: Vec<String> = if sweep {
                let mut g: Vec<String> = (0..t.rows.len()).filter_map(|r| t.text(r, "leg").map(str::to_string)).collect();
                g.dedup();
                g
            } else {
                vec![String::new()]
            };
            for g in &groups {
                let mut points = Vec::new();
                for r in 0..t.rows.len() {
                    let (Some(x), Some(v)) = (xs[r], ys[r]) else { continue };
                    if !(keep(x, spec.log_x) && keep(v, spec.log_y)) {
                        continue;
                    }
                    if sweep {
                        if t.text(r, "leg") != Some(g.as_str()) {
                            continue;
                        }
                        if t.text(r, "kind") == Some("event") {
                            let decay = t.text(r, "decay").filter(|d| !d.is_empty()).unwrap_or("event");
                            marks.push(Mark { at: (x, v), label: decay.to_string() });
                            continue;
                        }
                    }
                    points.push((x, v));
                }
                let mut label = y.clone();
                if let Some(n) = &t.name {
                    label = format!("{label} ({n})");
                }
                if groups.len() > 1 {
                    label = format!("{label}, {g}");
                }
                lines.push(Line { label, points });
            }
        }
    }
    let all: Vec<(f64, f64)> = lines.iter().flat_map(|l| l.points.iter().copied()).chain(marks.iter().map(|m| m.at)).collect();
    if all.is_empty() {
        return Err(TrimerError::invalid("y", spec.y.join(","), "no row has numbers in both the x and the y columns (positive ones, on a log axis)"));
    }
    let range = |v: Vec<f64>, log: bool| {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        if log {
            let (lo, hi) = if lo == hi { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
            (lo / 1.2, hi * 1.2)
        } else {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
            (lo - pad, hi + pad)
        }
    };
    let (x0, x1) = range(all.iter().map(|p| p.0).collect(), spec.log_x);
    let (y0, y1) = range(all.iter().map(|p| p.1).collect(), spec.log_y);
    let sweep_param = tables.first().and_then(|t| t.sweep_param.clone());
    let labels = (axis_label(std::slice::from_ref(&spec.x), sweep_param.as_deref()), axis_label(&spec.y, sweep_param.as_deref()));
    Ok(Prepared { lines, marks, x: (x0, x1), y: (y0, y1), labels })
}

/// The SVG plot of `spec`'s columns of `tables`, at [`PLOT_SIZE`].
pub fn plot_svg(tables: &[Table], spec: &PlotSpec) -> Result<String> {
    let bytes = plot_image(tables, spec, ImageFormat::Svg, PLOT_SIZE)?;
    Ok(String::from_utf8(bytes).expect("plotters writes UTF-8 SVG"))
}

/// The plot of `spec`'s columns of `tables` as an SVG or PNG file's bytes,
/// `size` (width, height) pixels.
pub fn plot_image(tables: &[Table], spec: &PlotSpec, format: ImageFormat, size: (u32, u32)) -> Result<Vec<u8>> {
    let p = prepare(tables, spec)?;
    let failed = |e: String| TrimerError::io("plot", std::io::Error::other(e));
    match format {
        ImageFormat::Svg => {
            if !(16..=16384).contains(&size.0) || !(16..=16384).contains(&size.1) {
                return Err(TrimerError::invalid("size", format!("{}x{}", size.0, size.1), "16 to 16384 pixels each way"));
            }
            register_font();
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                on_axes(&root, &p, spec).map_err(failed)?;
            }
            Ok(svg.into_bytes())
        }
        ImageFormat::Png => draw_png(size.0, size.1, |root| on_axes(root, &p, spec)),
    }
}

/// Draws `p` on `root`, with the axes' scales (linear or log) of `spec`.
fn on_axes<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &Prepared, spec: &PlotSpec) -> std::result::Result<(), String> {
    let ((x0, x1), (y0, y1)) = (p.x, p.y);
    match (spec.log_x, spec.log_y) {
        (false, false) => draw(root, x0..x1, y0..y1, p, spec),
        (true, false) => draw(root, (x0..x1).log_scale(), y0..y1, p, spec),
        (false, true) => draw(root, x0..x1, (y0..y1).log_scale(), p, spec),
        (true, true) => draw(root, (x0..x1).log_scale(), (y0..y1).log_scale(), p, spec),
    }
}

/// Draws the lines and marks on axes `xr`, `yr` on `root`.
fn draw<DB, XR, YR>(root: &DrawingArea<DB, Shift>, xr: XR, yr: YR, p: &Prepared, spec: &PlotSpec) -> std::result::Result<(), String>
where
    DB: DrawingBackend,
    XR: AsRangedCoord<Value = f64>,
    YR: AsRangedCoord<Value = f64>,
    XR::CoordDescType: ValueFormatter<f64>,
    YR::CoordDescType: ValueFormatter<f64>,
{
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let (lines, marks, labels) = (&p.lines, &p.marks, &p.labels);
    root.fill(&WHITE).map_err(|e| s(&e))?;
    let title = spec.title.clone().unwrap_or_else(|| format!("{} against {}", spec.y.join(", "), spec.x));
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| s(&e))?;
    chart.configure_mesh().x_desc(labels.0.as_str()).y_desc(labels.1.as_str()).label_style(("sans-serif", 14)).draw().map_err(|e| s(&e))?;
    for (k, l) in lines.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), color.stroke_width(2)))
            .map_err(|e| s(&e))?
            .label(l.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(l.points.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(|e| s(&e))?;
    }
    if !marks.is_empty() {
        chart
            .draw_series(marks.iter().map(|m| Cross::new(m.at, 7, RED.stroke_width(3))))
            .map_err(|e| s(&e))?
            .label("decay event")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(3)));
        chart
            .draw_series(marks.iter().map(|m| EmptyElement::at(m.at) + Text::new(m.label.clone(), (8, -18), ("sans-serif", 14).into_font().color(&RED))))
            .map_err(|e| s(&e))?;
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 14)).draw().map_err(|e| s(&e))?;
    root.present().map_err(|e| s(&e))?;
    Ok(())
}

/// The time-against-error plot of a `trimer bench` text (`trimer bench
/// --plot`): x the time column (`time_s`, `cpu_s`, `evolver_s`), y every
/// error column, log-log.
pub fn bench_plot(text: &str, title: &str, format: ImageFormat) -> Result<Vec<u8>> {
    let tables = read_bench(text);
    let first = tables.first().cloned().ok_or_else(|| TrimerError::invalid("plot", title, "this benchmark prints no time-against-error table (use bench bridge or bench minimizer)"))?;
    let x = ["time_s", "cpu_s", "evolver_s"].into_iter().find(|c| first.index(c).is_some()).ok_or_else(|| TrimerError::invalid("plot", title, "the table has no time column"))?;
    let y: Vec<String> = first.columns.iter().filter(|c| unit(c, None) == Some("relative")).cloned().collect();
    // every section has the same columns (one benchmark)
    let tables: Vec<Table> = tables.into_iter().filter(|t| t.columns == first.columns).collect();
    plot_image(&tables, &PlotSpec { x: x.into(), y, log_x: true, log_y: true, title: Some(title.into()) }, format, PLOT_SIZE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_of_known_columns() {
        assert_eq!(unit("F12", None), Some("gamma R"));
        assert_eq!(unit("pressure", None), Some("gamma/R"));
        assert_eq!(unit("energy", None), Some("gamma R^2"));
        assert_eq!(unit("volume", None), Some("R^3"));
        assert_eq!(unit("s12", None), Some("R"));
        assert_eq!(unit("param", Some("volume")), Some("R^3"));
        assert_eq!(unit("time_s", None), Some("s"));
        assert_eq!(unit("err.1", None), Some("relative"));
        assert_eq!(unit("P_err", None), Some("relative"));
        assert_eq!(unit("facets", None), None);
        assert_eq!(axis_label(&["F12".into(), "F13".into()], None), "F12, F13 [gamma R]");
        assert_eq!(axis_label(&["F12".into(), "pressure".into()], None), "F12 [gamma R], pressure [gamma/R]");
        assert_eq!(axis_label(&["param".into()], Some("gap")), "param (gap) [R]");
    }

    #[test]
    fn bench_sections_become_tables_with_unique_columns() {
        let text = "# head\n\n## s = 0, V = 0.05: exact F12 = 5.1\nlevel facets time_s F12_level err F12_est err claimed method P_err\n    0 48 0.10 5.0 1e-2 5.0 1e-2 1e-1 last 1e-2\n    1 192 0.40 5.1 3e-3 5.1 1e-3 4e-3 richardson 3e-3\n\n## s = 0.1, V = 0.05: x\n(a) rust\nlevel facets time_s iters\n 0 48 0.2 10\n";
        let t = read_bench(text);
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].name.as_deref(), Some("s = 0, V = 0.05"));
        assert_eq!(t[0].columns[4..7], ["err".to_string(), "F12_est".into(), "err.1".into()]);
        assert_eq!(t[0].rows.len(), 2);
        assert_eq!(t[1].name.as_deref(), Some("s = 0.1, V = 0.05 (a)"));
    }
}
