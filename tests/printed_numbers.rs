//! Numbers in the tables and the summary of `rotorvib run` print as the user means them: a
//! linear sweep in steps of 0.25 Hz lists 125, not 124.99999999999999; a rotor at 297 rpm puts
//! its N_b/rev at 24.75 Hz, not 24.749999999999996; the speeds of an rpm band are the decimals
//! the band's arithmetic gives. The frequencies are computed in Hz and go through rad/s, so each
//! is checked against the decimal an independent integer computation gives.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The example scenario with absolute data paths, edited by `edit`, run into `<tmp>/out`.
fn run_edited(edit: impl Fn(String) -> String) -> (tempfile::TempDir, PathBuf, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = std::fs::read_to_string(root.join("example-plant.toml"))
        .unwrap()
        .replace(
            "\"data/example-plant/",
            &format!("\"{}/", root.join("data/example-plant").display()),
        );
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, edit(text)).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (dir, out, String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The cells of column `col` of a CSV file (no quoted commas in these tables).
fn column(path: &Path, col: &str) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = head.iter().position(|h| *h == col).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().to_string())
        .collect()
}

/// `units / 10^decimals` as the shortest decimal text (`units` an integer).
fn decimal(units: i64, decimals: u32) -> String {
    let d = 10i64.pow(decimals);
    let (q, r) = (units / d, units % d);
    if r == 0 {
        return q.to_string();
    }
    let frac = format!("{:0width$}", r, width = decimals as usize);
    format!("{q}.{}", frac.trim_end_matches('0'))
}

#[test]
fn a_linear_sweep_in_decimal_steps_lists_its_decimals() {
    // 1 to 126 Hz in 501 points: steps of 0.25 Hz.
    let (_dir, out, stdout) = run_edited(|t| {
        t.replace(
            "freq_hz = [1.0, 100.0]\npoints = 400",
            "freq_hz = [1.0, 126.0]\npoints = 501\nlog = false",
        )
    });
    let cells = column(&out.join("floor-sweep.csv"), "freq_hz");
    // 4 configurations × 1 load case × (2 outputs, 1 ratio, pilot body parts…) rows per point.
    let per_point = cells.iter().filter(|c| *c == "1").count();
    assert!(per_point >= 4, "{per_point}");
    assert_eq!(cells.len(), 501 * per_point);
    let mut seen = std::collections::BTreeSet::new();
    for c in &cells {
        seen.insert(c.clone());
    }
    let want: std::collections::BTreeSet<String> =
        (0..501).map(|k| decimal(100 + 25 * k, 2)).collect();
    assert_eq!(seen, want, "the frequencies are not the 0.25 Hz steps");
    assert!(stdout.contains("sweep 1–126 Hz, 501 points"), "{stdout}");
    // The summary's range and peaks are points of the same grid.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let sweep = summary["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "floor-sweep")
        .unwrap()
        .clone();
    assert_eq!(sweep["sweep"]["freq_lo_hz"].as_f64(), Some(1.0));
    assert_eq!(sweep["sweep"]["freq_hi_hz"].as_f64(), Some(126.0));
    for peak in sweep["sweep"]["peaks"].as_array().unwrap() {
        let f = peak["at_hz"].as_f64().unwrap();
        assert_eq!((f * 4.0).fract(), 0.0, "peak at {f} Hz is not on the grid");
    }
}

#[test]
fn a_rotor_at_297_rpm_and_its_speed_band_print_as_decimals() {
    // 297 rpm: N_b/rev = 5 · 297 / 60 = 24.75 Hz; the rpm band ±5 % in 11 speeds steps by 1 %.
    let (_dir, out, stdout) = run_edited(|t| t.replace("rpm = 300.0", "rpm = 297.0"));
    for c in column(&out.join("nb-response.csv"), "freq_hz") {
        assert_eq!(c, "24.75");
    }
    let rpm = column(&out.join("rotor-speed.csv"), "rpm");
    let freq = column(&out.join("rotor-speed.csv"), "freq_hz");
    // rpm_k = 297 · (1 + 0.01 (k − 5)) = 29700 + 297 (k − 5) hundredths; f = 5 rpm / 60.
    let want_rpm: Vec<String> = (0..11)
        .map(|k| decimal(29_700 + 297 * (k - 5), 2))
        .collect();
    let want_hz: Vec<String> = (0..11)
        .map(|k| decimal(247_500 + 2_475 * (k - 5), 4))
        .collect();
    let mut rows = 0;
    for (r, f) in rpm.iter().zip(&freq) {
        let k = want_rpm
            .iter()
            .position(|w| w == r)
            .unwrap_or_else(|| panic!("rpm {r} is not a speed of the band {want_rpm:?}"));
        assert_eq!(*f, want_hz[k], "at {r} rpm");
        rows += 1;
    }
    assert!(rows >= 11 * 4, "{rows}");
    assert!(stdout.contains("N_b/rev = 24.750 Hz"), "{stdout}");
    assert!(stdout.contains("rpm 282.15–311.85"), "{stdout}");
}
