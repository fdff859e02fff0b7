//! A small SVG line plot (axes with ticks, labelled series with error bars,
//! landmark markers), deterministic text for byte-identical outputs.

use std::fmt::Write;

/// A labelled series of (x, y, x error, y error).
pub(crate) struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// A landmark marker.
pub(crate) struct Marker {
    pub x: f64,
    pub y: f64,
    pub label: String,
    /// `star` or `diamond`.
    pub symbol: &'static str,
    /// Drawn as an outline (reference values).
    pub hollow: bool,
}

pub(crate) struct Plot {
    title: String,
    x_label: String,
    y_label: String,
    pub series: Vec<Series>,
    pub markers: Vec<Marker>,
}

const COLORS: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
const W: f64 = 640.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 150.0;
const T: f64 = 40.0;
const B: f64 = 55.0;

/// A tick spacing of 1, 2 or 5 times a power of ten giving about 5 ticks.
fn tick_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p)
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

impl Plot {
    pub fn new(title: impl Into<String>, x_label: &str, y_label: &str) -> Plot {
        Plot { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), series: Vec::new(), markers: Vec::new() }
    }

    pub fn render(&self) -> String {
        let xs = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).chain(self.markers.iter().map(|m| m.x));
        let ys = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).chain(self.markers.iter().map(|m| m.y));
        let (x0, x1) = range(xs);
        let (y0, y1) = range(ys);
        let px = |x: f64| L + (x - x0) / (x1 - x0) * (W - L - R);
        let py = |y: f64| H - B - (y - y0) / (y1 - y0) * (H - T - B);
        let mut s = String::new();
        let _ = writeln!(s, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#);
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ = writeln!(s, r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#, (L + W - R) / 2.0, esc(&self.title));
        let _ = writeln!(s, r#"<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="black"/>"#, W - L - R, H - T - B);
        // ticks
        for (lo, hi, horizontal) in [(x0, x1, true), (y0, y1, false)] {
            let st = tick_step(hi - lo);
            let mut k = (lo / st).ceil() as i64;
            while (k as f64) * st <= hi {
                let v = k as f64 * st;
                let text = format!("{}", (v / st).round() * st).chars().take(8).collect::<String>();
                if horizontal {
                    let x = px(v);
                    let _ = writeln!(s, r#"<line x1="{x:.2}" y1="{}" x2="{x:.2}" y2="{}" stroke="black"/><text x="{x:.2}" y="{}" text-anchor="middle">{text}</text>"#, H - B, H - B + 5.0, H - B + 18.0);
                } else {
                    let y = py(v);
                    let _ = writeln!(s, r#"<line x1="{}" y1="{y:.2}" x2="{L}" y2="{y:.2}" stroke="black"/><text x="{}" y="{:.2}" text-anchor="end">{text}</text>"#, L - 5.0, L - 8.0, y + 4.0);
                }
                k += 1;
            }
        }
        let _ = writeln!(s, r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#, (L + W - R) / 2.0, H - 15.0, esc(&self.x_label));
        let _ = writeln!(s, r#"<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>"#, (T + H - B) / 2.0, (T + H - B) / 2.0, esc(&self.y_label));
        if self.series.is_empty() && self.markers.is_empty() {
            let _ = writeln!(s, r#"<text x="{}" y="{}" text-anchor="middle" fill="gray">no data</text>"#, (L + W - R) / 2.0, (T + H - B) / 2.0);
        }
        for (i, ser) in self.series.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            let path: Vec<String> = ser.points.iter().map(|p| format!("{:.2},{:.2}", px(p.0), py(p.1))).collect();
            if path.len() > 1 {
                let _ = writeln!(s, r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.5"/>"#, path.join(" "));
            }
            for p in &ser.points {
                let (x, y) = (px(p.0), py(p.1));
                if p.2 > 0.0 {
                    let _ = writeln!(s, r#"<line x1="{:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="{c}"/>"#, px(p.0 - p.2), px(p.0 + p.2));
                }
                if p.3 > 0.0 {
                    let _ = writeln!(s, r#"<line x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}" stroke="{c}"/>"#, py(p.1 - p.3), py(p.1 + p.3));
                }
                let _ = writeln!(s, r#"<circle cx="{x:.2}" cy="{y:.2}" r="3" fill="{c}"/>"#);
            }
            let ly = T + 14.0 + 16.0 * i as f64;
            let _ = writeln!(s, r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#, W - R + 10.0, W - R + 30.0, W - R + 35.0, ly + 4.0, esc(&ser.label));
        }
        for (j, m) in self.markers.iter().enumerate() {
            let (x, y) = (px(m.x), py(m.y));
            let shape = match m.symbol {
                "star" => {
                    let pts: Vec<String> = (0..10)
                        .map(|k| {
                            let r = if k % 2 == 0 { 8.0 } else { 3.5 };
                            let a = std::f64::consts::PI * (k as f64 / 5.0 - 0.5);
                            format!("{:.2},{:.2}", x + r * a.cos(), y + r * a.sin())
                        })
                        .collect();
                    format!(r#"<polygon points="{}""#, pts.join(" "))
                }
                _ => format!(r#"<polygon points="{:.2},{:.2} {:.2},{:.2} {:.2},{:.2} {:.2},{:.2}""#, x, y - 7.0, x + 6.0, y, x, y + 7.0, x - 6.0, y),
            };
            let fill = if m.hollow { r#" fill="none" stroke="gray""# } else { r#" fill="black""# };
            let _ = writeln!(s, "{shape}{fill}/>");
            let ly = T + 14.0 + 16.0 * (self.series.len() + j) as f64;
            let _ = writeln!(s, r#"<text x="{}" y="{}">{} {}</text>"#, W - R + 10.0, ly + 4.0, if m.hollow { "(hollow)" } else { "(filled)" }, esc(&m.label));
        }
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round() {
        assert_eq!(tick_step(1.0), 0.2);
        assert_eq!(tick_step(0.3), 0.1);
        let mut p = Plot::new("t", "V", "s12");
        p.series.push(Series { label: "a<b".into(), points: vec![(0.1, 0.2, 0.01, 0.0), (0.2, 0.3, 0.0, 0.0)] });
        let s = p.render();
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n") && s.contains("a&lt;b"), "{s}");
    }
}
