//! Render: a picture of a solved scene (the beads and the whole liquid
//! surface) as SVG, made here without a plotting crate, or as PNG (the same
//! drawing rasterised by plotters' bitmap backend, [`Picture::png`]).
//!
//! What is drawn: the whole liquid surface ([`crate::export::LiquidSurface::whole`],
//! the same triangles `--export-mesh` writes) and each bead as an icosphere
//! ([`crate::export::bead_sphere`]), in an orthographic projection per
//! [`View`] (the paper's Fig. 1a: from above, along z; Fig. 3-like: from the
//! side, along the bead-3 axis), and a section ([`View::cut`], Fig. 3b: the
//! cut along the symmetry plane, the beads' discs and the liquid interface's
//! curves, each liquid triangle crossing the plane giving one segment). One
//! panel per view, side by side; [`render_scene`] draws all three.
//!
//! How: back faces are dropped (triangles whose outward normal points away
//! from the viewer: the liquid body and the beads together are one closed
//! solid whose outer boundary is what is seen, and every surface here is
//! oriented outward), the rest drawn far to near by the depth of their
//! centroids (painter's algorithm; exact for the convex beads, and for a
//! liquid surface whose triangles are small against its curvature), each
//! filled with a Lambert shade (ambient plus diffuse from a fixed light over
//! the viewer's shoulder). Each triangle is stroked in its own fill colour so
//! antialiasing leaves no hairline seams; a circle under everything outlines
//! each bead's visible silhouette.
//!
//! Size: about 80 bytes per drawn triangle, and about half the triangles face
//! the viewer: a picture of a fine level is megabytes (a level-3 trimer,
//! 98k triangles whole, about 8 MB for both views). Exact bridges are drawn
//! coarser than they are exported ([`RENDER_MERIDIAN_SAMPLES`]).
//!
//! Picture structure (what the tests read back): one `<g class="view"
//! id="top|side">` per panel holding first one `<circle class="bead-outline">`
//! per bead at its projected centre and radius (pixels, the panel's own
//! coordinates: x right, y down), then one `<path class="l|b" d="M..L.. ..z"
//! color="#rrggbb">` per drawn triangle in drawing order (l: liquid, b: bead;
//! filled and stroked in `color` by the picture's style sheet). A section's
//! panel holds one `<circle class="bead-cut">` per bead the plane cuts and
//! one `<path class="cut" d="Mx yLx y...">` of the interface's segments.
//!
//! Durable writes as in [`crate::export`]: [`PictureFile::create`] checks
//! the extension (`.svg` or `.png`) and creates the temporary file before
//! the solve; [`PictureFile::finish`] writes, syncs and renames it over the
//! target.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use tempfile::NamedTempFile;

use crate::error::{Result, TrimerError};
use crate::export::{bead_sphere, temp_beside, write_and_persist, LiquidSurface, TriSurface};
use crate::image::ImageFormat;
use crate::scene::Bead;

/// An orthographic view: the direction to the viewer and the direction that
/// is up on the page (made perpendicular to the first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The panel's id in the SVG (`top`, `side`).
    pub name: &'static str,
    pub toward_viewer: Vector3<f64>,
    pub up: Vector3<f64>,
    /// A section instead of a projection: the plane through this point,
    /// normal to `toward_viewer` (the paper's Fig. 3b cut).
    pub section: Option<Point3<f64>>,
}

impl View {
    /// From above: looking down the z axis, x to the right, y up the page.
    pub fn top() -> View {
        View { name: "top", toward_viewer: Vector3::z(), up: Vector3::y(), section: None }
    }

    /// From the side, along the bead-3 axis (the line from the midpoint of
    /// beads 1 and 2 to bead 3; the y axis for two beads), the viewer on the
    /// side of beads 1 and 2, z up the page.
    pub fn side(beads: &[Bead]) -> View {
        let axis = match beads {
            [a, b, c, ..] => (c.center.coords - (a.center.coords + b.center.coords) / 2.0).try_normalize(1e-12),
            _ => None,
        };
        View { name: "side", toward_viewer: -axis.unwrap_or_else(Vector3::y), up: Vector3::z(), section: None }
    }

    /// The cut along a symmetry plane (the paper's Fig. 3b): for three
    /// beads the plane normal to the line of beads 1 and 2 through their
    /// midpoint (through the gap s12, bead 3 and the throat), z up the page;
    /// for two beads the plane z = 0 through both centres (the meridian
    /// profile of the bridge), y up the page.
    pub fn cut(beads: &[Bead]) -> View {
        match beads {
            [a, b] => View { name: "cut", toward_viewer: Vector3::z(), up: Vector3::y(), section: Some(Point3::from((a.center.coords + b.center.coords) / 2.0)) },
            [a, b, ..] => View {
                name: "cut",
                toward_viewer: (b.center - a.center).try_normalize(1e-12).unwrap_or_else(Vector3::x),
                up: Vector3::z(),
                section: Some(Point3::from((a.center.coords + b.center.coords) / 2.0)),
            },
            _ => View { name: "cut", toward_viewer: Vector3::z(), up: Vector3::y(), section: Some(Point3::origin()) },
        }
    }

    /// (right, up, toward the viewer): an orthonormal right-handed frame.
    fn frame(&self) -> Result<(Vector3<f64>, Vector3<f64>, Vector3<f64>)> {
        let w = self.toward_viewer.try_normalize(1e-12);
        let up = w.and_then(|w| (self.up - w * self.up.dot(&w)).try_normalize(1e-9));
        match (w, up) {
            (Some(w), Some(up)) => Ok((up.cross(&w), up, w)),
            _ => Err(TrimerError::invalid("view", self.name, "a non-zero viewing direction and an up direction not along it")),
        }
    }
}

/// Meridian samples (contact line to mid-plane) of an exact bridge in a picture.
pub const RENDER_MERIDIAN_SAMPLES: usize = 24;

/// Azimuthal segments of an exact bridge in a picture.
pub const RENDER_AZIMUTH_SEGMENTS: usize = 64;

/// The picture of a solved scene's surface: [`render_svg`] of
/// `surface` made whole (exact bridges sampled at [`RENDER_MERIDIAN_SAMPLES`]
/// x [`RENDER_AZIMUTH_SEGMENTS`]) and `beads`, from above, from the side and
/// cut along the symmetry plane.
pub fn render_scene(surface: &LiquidSurface, beads: &[Bead], opts: &RenderOptions) -> Result<Picture> {
    let whole = surface.whole_sampled(RENDER_MERIDIAN_SAMPLES, RENDER_AZIMUTH_SEGMENTS)?;
    render_svg(&whole, beads, &[View::top(), View::side(beads), View::cut(beads)], opts)
}

/// The section of `s` by the plane through `o` with unit normal `w`: one
/// segment per triangle that crosses it. A vertex on the plane counts as on
/// its positive side, so a mirror seam lying in the plane gives each of its
/// edges once (from the triangle on the negative side).
fn section(s: &TriSurface, o: &Point3<f64>, w: &Vector3<f64>) -> Vec<[Point3<f64>; 2]> {
    let mut out = Vec::new();
    for t in &s.triangles {
        let p = t.map(|i| s.vertices[i]);
        let d = p.map(|q| (q - o).dot(w));
        let mut pts = Vec::with_capacity(2);
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            if (d[a] >= 0.0) != (d[b] >= 0.0) {
                let f = d[a] / (d[a] - d[b]);
                pts.push(p[a] + (p[b] - p[a]) * f);
            }
        }
        if let [a, b] = pts[..] {
            out.push([a, b]);
        }
    }
    out
}

/// How big and how fine the picture is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Width and height of one panel, in pixels.
    pub panel_px: f64,
    /// Icosphere subdivisions of each bead (20 * 4^k triangles).
    pub bead_subdivisions: u32,
}

impl Default for RenderOptions {
    /// 480 px panels, beads of 1280 triangles.
    fn default() -> Self {
        RenderOptions { panel_px: 480.0, bead_subdivisions: 3 }
    }
}

/// A rendered picture: the SVG text and what it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    pub svg: String,
    /// Polygons drawn per view (liquid, beads), in the order of the views.
    pub polygons: Vec<(usize, usize)>,
    /// Size of the whole liquid surface drawn from.
    pub liquid_vertices: usize,
    pub liquid_triangles: usize,
    /// What the SVG draws, kept for [`Picture::png`].
    panels: Vec<Panel>,
    size: f64,
}

/// Base colours (sRGB 0..1) of the liquid and of the beads.
const LIQUID: [f64; 3] = [0.25, 0.55, 0.95];
const BEAD: [f64; 3] = [0.80, 0.78, 0.74];
/// Ambient share of the shade; the rest is diffuse.
const AMBIENT: f64 = 0.35;

fn shade(base: [f64; 3], n: &Vector3<f64>, light: &Vector3<f64>) -> [u8; 3] {
    let k = AMBIENT + (1.0 - AMBIENT) * n.dot(light).max(0.0);
    base.map(|b| (255.0 * (b * k).clamp(0.0, 1.0)).round() as u8)
}

/// A point in pixels, to 0.1 px, without trailing zeros ("12.5 7").
fn px(p: (f64, f64)) -> String {
    let f = |x: f64| {
        let s = format!("{:.1}", x);
        let s = s.strip_suffix(".0").unwrap_or(&s).to_string();
        if s == "-0" { "0".to_string() } else { s }
    };
    format!("{} {}", f(p.0), f(p.1))
}

/// A triangle ready to draw.
#[derive(Clone, Debug, PartialEq)]
struct Face {
    depth: f64,
    liquid: bool,
    pts: [(f64, f64); 3],
    rgb: [u8; 3],
}

/// One view's drawing, in the picture's pixels: its caption, the bead
/// outlines (centre, radius) and the faces far to near.
#[derive(Clone, Debug, PartialEq)]
struct Panel {
    name: &'static str,
    x0: f64,
    caption: &'static str,
    outlines: Vec<((f64, f64), f64)>,
    faces: Vec<Face>,
    /// A section: the beads' discs (centre, radius) and the liquid
    /// interface's segments, in pixels.
    discs: Vec<((f64, f64), f64)>,
    segments: Vec<[(f64, f64); 2]>,
}

/// The picture of `liquid` and `beads` in `views` (one panel each).
/// Errors (`InvalidInput`): no view, a panel size outside 16..=8192 px, a
/// bad view, a bad bead, a surface with a bad index.
pub fn render_svg(liquid: &TriSurface, beads: &[Bead], views: &[View], opts: &RenderOptions) -> Result<Picture> {
    if views.is_empty() {
        return Err(TrimerError::invalid("views", 0, "at least one view"));
    }
    if !(16.0..=8192.0).contains(&opts.panel_px) {
        return Err(TrimerError::invalid("panel size", opts.panel_px, "16 to 8192 pixels"));
    }
    let n = liquid.vertices.len();
    if let Some(t) = liquid.triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
        return Err(TrimerError::invalid("liquid surface", format!("triangle {t:?}"), format!("vertex indices below {n}")));
    }
    let spheres: Vec<TriSurface> = beads.iter().map(|b| bead_sphere(b, opts.bead_subdivisions)).collect::<Result<_>>()?;
    let size = opts.panel_px;
    let mut panels = Vec::with_capacity(views.len());
    for (k, view) in views.iter().enumerate() {
        let (right, up, w) = view.frame()?;
        let x0 = k as f64 * size;
        if let Some(o) = view.section {
            panels.push(section_panel(liquid, beads, (right, up, w), &o, x0, size, view.name)?);
            continue;
        }
        // Light from the upper left, over the viewer's shoulder.
        let light = (w * 2.0 + up - right).normalize();
        // Fit every bead and the liquid into the panel with a margin.
        let project = |p: &Point3<f64>| (p.coords.dot(&right), p.coords.dot(&up));
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        let mut grow = |x: f64, y: f64, r: f64| {
            lo = (lo.0.min(x - r), lo.1.min(y - r));
            hi = (hi.0.max(x + r), hi.1.max(y + r));
        };
        for b in beads {
            let (x, y) = project(&b.center);
            grow(x, y, b.radius);
        }
        for p in &liquid.vertices {
            let (x, y) = project(p);
            grow(x, y, 0.0);
        }
        if !(lo.0.is_finite() && hi.0.is_finite()) {
            return Err(TrimerError::invalid("scene", "nothing to draw", "beads or a liquid surface"));
        }
        let extent = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-9);
        let scale = 0.9 * size / extent;
        let (cx, cy) = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        let to_px = |p: &Point3<f64>| {
            let (x, y) = project(p);
            (x0 + size / 2.0 + scale * (x - cx), size / 2.0 - scale * (y - cy))
        };
        let mut faces = Vec::new();
        let parts = std::iter::once((liquid, true)).chain(spheres.iter().map(|s| (s, false)));
        for (s, is_liquid) in parts {
            for t in &s.triangles {
                let [a, b, c] = t.map(|i| s.vertices[i]);
                let normal = (b - a).cross(&(c - a));
                let Some(unit) = normal.try_normalize(0.0) else { continue };
                if unit.dot(&w) <= 0.0 {
                    continue; // facing away
                }
                let depth = (a.coords + b.coords + c.coords).dot(&w) / 3.0;
                faces.push(Face { depth, liquid: is_liquid, pts: [to_px(&a), to_px(&b), to_px(&c)], rgb: shade(if is_liquid { LIQUID } else { BEAD }, &unit, &light) });
            }
        }
        faces.sort_by(|a, b| a.depth.total_cmp(&b.depth));
        let caption = match view.name {
            "top" => "from above (along z)",
            "side" => "from the side (along the bead-3 axis)",
            other => other,
        };
        let outlines = beads.iter().map(|b| (to_px(&b.center), scale * b.radius)).collect();
        panels.push(Panel { name: view.name, x0, caption, outlines, faces, discs: Vec::new(), segments: Vec::new() });
    }
    let polygons = panels.iter().map(|p| (p.faces.iter().filter(|f| f.liquid).count(), p.faces.iter().filter(|f| !f.liquid).count())).collect();
    let svg = svg_of(&panels, size, liquid.triangles.len());
    Ok(Picture { svg, polygons, liquid_vertices: liquid.vertices.len(), liquid_triangles: liquid.triangles.len(), panels, size })
}

/// The panel of a section view: the plane through `o` normal to `w`, seen
/// with `right`, `up` across the page, fitted to what it cuts (the whole
/// scene when it cuts nothing).
fn section_panel(liquid: &TriSurface, beads: &[Bead], (right, up, w): (Vector3<f64>, Vector3<f64>, Vector3<f64>), o: &Point3<f64>, x0: f64, size: f64, name: &'static str) -> Result<Panel> {
    let plane = |p: &Point3<f64>| ((p - o).dot(&right), (p - o).dot(&up));
    let discs: Vec<((f64, f64), f64)> = beads
        .iter()
        .filter_map(|b| {
            let d = (b.center - o).dot(&w);
            (d.abs() < b.radius).then(|| (plane(&b.center), (b.radius * b.radius - d * d).sqrt()))
        })
        .collect();
    let segments: Vec<[(f64, f64); 2]> = section(liquid, o, &w).iter().map(|[a, b]| [plane(a), plane(b)]).collect();
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    let mut grow = |x: f64, y: f64, r: f64| {
        lo = (lo.0.min(x - r), lo.1.min(y - r));
        hi = (hi.0.max(x + r), hi.1.max(y + r));
    };
    for ((x, y), r) in &discs {
        grow(*x, *y, *r);
    }
    for (x, y) in segments.iter().flatten() {
        grow(*x, *y, 0.0);
    }
    if discs.is_empty() && segments.is_empty() {
        for b in beads {
            let (x, y) = plane(&b.center);
            grow(x, y, b.radius);
        }
    }
    if !(lo.0.is_finite() && hi.0.is_finite()) {
        return Err(TrimerError::invalid("scene", "nothing to draw", "beads or a liquid surface"));
    }
    let scale = 0.9 * size / (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-9);
    let (cx, cy) = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
    let to_px = |(x, y): (f64, f64)| (x0 + size / 2.0 + scale * (x - cx), size / 2.0 - scale * (y - cy));
    Ok(Panel {
        name,
        x0,
        caption: "cut along the symmetry plane",
        outlines: Vec::new(),
        faces: Vec::new(),
        discs: discs.iter().map(|(c, r)| (to_px(*c), scale * r)).collect(),
        segments: segments.iter().map(|[a, b]| [to_px(*a), to_px(*b)]).collect(),
    })
}

/// The SVG text of `panels` (the structure in the module doc).
fn svg_of(panels: &[Panel], size: f64, liquid_triangles: usize) -> String {
    let mut svg = String::new();
    let width = size * panels.len() as f64;
    let _ = writeln!(svg, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{size}" viewBox="0 0 {width} {size}" stroke-linejoin="round" stroke-width="0.6">"#
    );
    // Each path is filled and stroked in its own colour (no hairline seams).
    let _ = writeln!(svg, "<style>path{{fill:currentColor;stroke:currentColor}} path.cut{{fill:none;stroke:#1f5fbf;stroke-width:2}}</style>");
    let _ = writeln!(svg, "<title>trimer: beads and liquid surface ({liquid_triangles} liquid triangles)</title>");
    let _ = writeln!(svg, r#"<rect width="{width}" height="{size}" fill="white"/>"#);
    for p in panels {
        let _ = writeln!(svg, r#"<g class="view" id="{}">"#, p.name);
        let _ = writeln!(svg, r#"<text x="{}" y="18" font-family="sans-serif" font-size="14">{}</text>"#, p.x0 + 8.0, p.caption);
        // Outlines under everything: half of each stroke shows outside its
        // bead where nothing nearer covers it (the visible silhouette).
        for ((x, y), r) in &p.outlines {
            let _ = writeln!(svg, r##"<circle class="bead-outline" cx="{x:.2}" cy="{y:.2}" r="{r:.2}" fill="none" stroke="#555" stroke-width="1.6"/>"##);
        }
        for ((x, y), r) in &p.discs {
            let _ = writeln!(svg, r##"<circle class="bead-cut" cx="{x:.2}" cy="{y:.2}" r="{r:.2}" fill="#cdc7bd" stroke="#555" stroke-width="1.6"/>"##);
        }
        if !p.segments.is_empty() {
            let d: String = p.segments.iter().map(|[a, b]| format!("M{}L{}", px(*a), px(*b))).collect();
            let _ = writeln!(svg, r#"<path class="cut" d="{d}"/>"#);
        }
        for f in &p.faces {
            let [a, b, c] = f.pts;
            let [r, g, bl] = f.rgb;
            let _ = writeln!(svg, r#"<path class="{}" d="M{}L{} {}z" color="{}"/>"#, if f.liquid { "l" } else { "b" }, px(a), px(b), px(c), format_args!("#{r:02x}{g:02x}{bl:02x}"));
        }
        let _ = writeln!(svg, "</g>");
    }
    let _ = writeln!(svg, "</svg>");
    svg
}

impl Picture {
    /// The picture as PNG bytes, the SVG's size in pixels: the same panels,
    /// outlines and faces, drawn with plotters' bitmap backend (each face
    /// filled, then its edges drawn in its colour, the raster form of the
    /// SVG's same-colour stroke that leaves no seams), the captions in the
    /// embedded font ([`crate::image`]).
    pub fn png(&self) -> Result<Vec<u8>> {
        use plotters::prelude::*;
        let (w, h) = ((self.size * self.panels.len() as f64).round() as u32, self.size.round() as u32);
        let ip = |p: (f64, f64)| (p.0.round() as i32, p.1.round() as i32);
        crate::image::draw_png(w, h, |root| {
            let e = |e: &dyn std::fmt::Display| e.to_string();
            root.fill(&WHITE).map_err(|x| e(&x))?;
            let outline = RGBColor(0x55, 0x55, 0x55).stroke_width(2);
            for p in &self.panels {
                for (c, r) in &p.outlines {
                    root.draw(&Circle::new(ip(*c), r.round() as i32, outline)).map_err(|x| e(&x))?;
                }
                for (c, r) in &p.discs {
                    root.draw(&Circle::new(ip(*c), r.round() as i32, RGBColor(0xcd, 0xc7, 0xbd).filled())).map_err(|x| e(&x))?;
                    root.draw(&Circle::new(ip(*c), r.round() as i32, outline)).map_err(|x| e(&x))?;
                }
                let cut = RGBColor(0x1f, 0x5f, 0xbf).stroke_width(2);
                for [a, b] in &p.segments {
                    root.draw(&PathElement::new(vec![ip(*a), ip(*b)], cut)).map_err(|x| e(&x))?;
                }
                for f in &p.faces {
                    let color = RGBColor(f.rgb[0], f.rgb[1], f.rgb[2]);
                    let pts: Vec<(i32, i32)> = f.pts.iter().map(|q| ip(*q)).collect();
                    root.draw(&Polygon::new(pts.clone(), color.filled())).map_err(|x| e(&x))?;
                    root.draw(&PathElement::new(vec![pts[0], pts[1], pts[2], pts[0]], color)).map_err(|x| e(&x))?;
                }
                root.draw(&Text::new(p.caption, ((p.x0 + 8.0) as i32, 6), ("sans-serif", 14).into_font())).map_err(|x| e(&x))?;
            }
            Ok(())
        })
    }
}

/// A picture file opened before the work (see the module doc): SVG or
/// PNG by the extension.
#[derive(Debug)]
pub struct PictureFile {
    path: PathBuf,
    format: ImageFormat,
    tmp: NamedTempFile,
}

impl PictureFile {
    /// Checks the extension (`.svg` or `.png`, field `render`) and creates
    /// the temporary file beside `path` (`Io` if the directory is missing
    /// or not writable).
    pub fn create(path: impl AsRef<Path>) -> Result<PictureFile> {
        let path = path.as_ref().to_path_buf();
        let format = ImageFormat::from_path("render", &path)?;
        let tmp = temp_beside(&path)?;
        Ok(PictureFile { path, format, tmp })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn format(&self) -> ImageFormat {
        self.format
    }

    /// Writes the picture in the file's format and moves it into place.
    pub fn finish(self, picture: &Picture) -> Result<PathBuf> {
        let bytes = match self.format {
            ImageFormat::Svg => picture.svg.clone().into_bytes(),
            ImageFormat::Png => picture.png()?,
        };
        write_and_persist(self.tmp, &self.path, |w| w.write_all(&bytes))?;
        Ok(self.path)
    }
}
