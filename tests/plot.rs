//! `trimer plot` and `trimer bench --plot`: the plots of a sweep and of a
//! bench table are valid SVG with their axes named (with units), legends and
//! the sweep's decay event marked; a column that is not in the file is an
//! error naming it and listing the columns; a bad output name is refused
//! before any work.

use std::process::Command;

mod common;
use common::decode_png;

fn trimer(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trimer")).args(args).env("TRIMER_EVOLVER", "/nonexistent/evolver").output().expect("run trimer");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The text of every `<text>` element of a valid SVG document.
fn svg_texts(path: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("not valid XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants().filter(|n| n.has_tag_name("text")).filter_map(|n| n.text()).map(|t| t.trim().to_string()).collect()
}

#[test]
fn a_sweep_plot_is_svg_with_named_axes_legend_and_the_decay_marked() {
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("drain.csv");
    let c = csv.to_str().unwrap();
    // three bridges drained until the gap bridge is sucked up (exact engine, < 1 s)
    let (code, _, err) = trimer(&["sweep", "--param", "volume", "--from", "0.1", "--to", "0.002", "--steps", "14", "--morphology", "bridges", "--gaps", "0.05,0,0", "--out", c]);
    assert_eq!(code, 0, "{err}");
    let svg = d.path().join("drain.svg");
    let (code, out, err) = trimer(&["plot", c, "--x", "param", "--y", "F12,F13", "--out", svg.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty(), "{out}");
    let texts = svg_texts(&svg);
    for want in ["param (volume) [R^3]", "F12, F13 [gamma R]", "F12", "F13", "decay event", "volume_exchange"] {
        assert!(texts.iter().any(|t| t == want), "no text {want:?} in {texts:?}");
    }
    // other columns, log axis
    let (code, _, err) = trimer(&["plot", c, "--x", "volume", "--y", "pressure", "--log-x", "--out", svg.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let texts = svg_texts(&svg);
    assert!(texts.iter().any(|t| t == "volume [R^3]") && texts.iter().any(|t| t == "pressure [gamma/R]"), "{texts:?}");
}

/// A time-against-error table as `trimer bench bridge` prints it (numbers
/// of a measured run, shortened).
const BENCH: &str = "# evolver bridge: time against error per refinement level (theta0 = 5 deg, 1/8 model, levels 0..=3)

## s = 0, V = 0.05: exact F12 = 5.146446, P = -3.387637
level  facets   time_s  F12_level       err    F12_est       err   claimed     method     P_err
    0      48     0.21   5.080000  1.29e-2   5.080000  1.29e-2  5.10e-2       last  2.10e-2
    1     192     0.90   5.130000  3.20e-3   5.146000  8.70e-5  1.90e-3 richardson  5.30e-3
    2     768     3.80   5.142000  8.60e-4   5.146400  9.00e-6  4.10e-4 richardson  1.30e-3

## s = 0.1, V = 0.05: exact F12 = 3.174004, P = -4.336720
level  facets   time_s  F12_level       err    F12_est       err   claimed     method     P_err
    0      48     0.18   3.120000  1.70e-2   3.120000  1.70e-2  6.00e-2       last  2.50e-2
    1     192     0.80   3.160000  4.40e-3   3.173500  1.60e-4  2.40e-3 richardson  6.10e-3
";

#[test]
fn a_bench_table_plot_is_svg_with_named_axes() {
    let d = tempfile::tempdir().unwrap();
    let txt = d.path().join("bench.txt");
    std::fs::write(&txt, BENCH).unwrap();
    let svg = d.path().join("bench.svg");
    let (code, _, err) = trimer(&["plot", txt.to_str().unwrap(), "--x", "time_s", "--y", "err.1,claimed", "--log-x", "--log-y", "--out", svg.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let texts = svg_texts(&svg);
    for want in ["time_s [s]", "err.1, claimed [relative]", "err.1 (s = 0, V = 0.05)", "claimed (s = 0.1, V = 0.05)"] {
        assert!(texts.iter().any(|t| t == want), "no text {want:?} in {texts:?}");
    }
    // what `trimer bench --plot` draws from the same text: every error column, log-log
    let svg = trimer::plot::bench_plot(BENCH, "bench bridge", trimer::image::ImageFormat::Svg).unwrap();
    let svg = String::from_utf8(svg).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).map(str::trim).collect();
    assert!(texts.contains(&"time_s [s]") && texts.contains(&"err, err.1, claimed, P_err [relative]"), "{texts:?}");
}

#[test]
fn an_unknown_column_is_named_with_the_available_ones() {
    let d = tempfile::tempdir().unwrap();
    let txt = d.path().join("bench.txt");
    std::fs::write(&txt, BENCH).unwrap();
    let svg = d.path().join("never.svg");
    let (code, _, err) = trimer(&["plot", txt.to_str().unwrap(), "--x", "time_s", "--y", "F13_est", "--out", svg.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("F13_est") && err.contains("no such column") && err.contains("time_s, F12_level, err, F12_est, err.1, claimed"), "{err}");
    let (code, _, err) = trimer(&["plot", txt.to_str().unwrap(), "--x", "time", "--y", "err", "--out", svg.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("invalid x = time"), "{err}");
    assert!(!svg.exists());
}

#[test]
fn a_bad_output_is_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    // the output is checked first: the missing input is never read
    let missing = d.path().join("missing.csv");
    for out in ["plot.pdf", "plot", "no/such/dir/plot.png"] {
        let o = d.path().join(out);
        let (code, _, err) = trimer(&["plot", missing.to_str().unwrap(), "--x", "param", "--y", "F12", "--out", o.to_str().unwrap()]);
        assert_eq!(code, 2, "{out}: {err}");
        assert!(err.contains("invalid out") && !err.contains("missing.csv"), "{out}: {err}");
    }
    // bench: the plot file and the target are checked before the benchmark runs
    // (no evolver is looked for)
    let (code, _, err) = trimer(&["bench", "bridge", "--plot", d.path().join("b.gif").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("invalid plot") && err.contains(".svg or .png") && !err.contains("not found"), "{err}");
    let (code, _, err) = trimer(&["plot", missing.to_str().unwrap(), "--x", "a", "--y", "b", "--out", d.path().join("p.png").to_str().unwrap(), "--size", "8x8"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--size") && err.contains("16 to 16384"), "{err}");
    let (code, out, err) = trimer(&["bench", "axisym", "--plot", d.path().join("b.svg").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty() && err.contains("bench bridge and bench minimizer"), "{err}");
}

#[test]
fn a_png_plot_decodes_at_the_requested_size_with_lines_marks_and_text() {
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("drain.csv");
    let c = csv.to_str().unwrap();
    let (code, _, err) = trimer(&["sweep", "--param", "volume", "--from", "0.1", "--to", "0.002", "--steps", "14", "--morphology", "bridges", "--gaps", "0.05,0,0", "--out", c]);
    assert_eq!(code, 0, "{err}");
    let out = d.path().join("drain.PNG");
    let (code, _, err) = trimer(&["plot", c, "--x", "param", "--y", "F12,F13", "--out", out.to_str().unwrap(), "--size", "640x400"]);
    assert_eq!(code, 0, "{err}");
    let (w, h, px) = decode_png(&std::fs::read(&out).unwrap());
    assert_eq!((w, h), (640, 400));
    let mut colours: Vec<[u8; 3]> = px.clone();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 20, "{} distinct colours", colours.len());
    // white background, dark text and axes, the red decay crosses
    let count = |f: &dyn Fn(&[u8; 3]) -> bool| px.iter().filter(|p| f(p)).count();
    assert!(count(&|p| *p == [255, 255, 255]) > px.len() / 2);
    assert!(count(&|p| p.iter().all(|&c| c < 80)) > 500, "text and axes");
    assert!(count(&|p| p[0] > 200 && p[1] < 60 && p[2] < 60) > 50, "red decay marks");
    // bench --plot's PNG: the default size
    let bytes = trimer::plot::bench_plot(BENCH, "bench bridge", trimer::image::ImageFormat::Png).unwrap();
    let (w, h, _) = decode_png(&bytes);
    assert_eq!((w, h), trimer::plot::PLOT_SIZE);
}
