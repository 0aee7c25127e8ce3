//! UFF-58 and CSV writers: a hand-written UFF fixture, exact layout of the fixed fields,
//! round trips within the format's precision, and CSV quoting and exactness.

use std::path::Path;

use faer::c64;
use rotorvib_io::*;

fn record(freq_hz: Vec<f64>, values: Vec<c64>) -> Uff58Record {
    Uff58Record {
        id_lines: [
            "ckpt1.az / hub.fz".into(),
            "rotorvib".into(),
            "NONE".into(),
            "NONE".into(),
            "NONE".into(),
        ],
        function_type: FunctionType::FrequencyResponse,
        function_id: 1,
        version: 0,
        load_case: 0,
        response_entity: "ckpt1".into(),
        response_node: 7,
        response_direction: UffDirection::PLUS_Z,
        reference_entity: "hub".into(),
        reference_node: 100,
        reference_direction: UffDirection::from_code(-3).unwrap(),
        abscissa: Uff58Axis::frequency_hz(),
        ordinate: Uff58Axis::acceleration_m_s2(),
        denominator: Uff58Axis::force_n(),
        z_axis: Uff58Axis::none(),
        z_value: 0.0,
        freq_hz,
        values,
    }
}

#[test]
fn hand_written_uff_fixture_reads_known_values() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/frf_hand.uff");
    let recs = read_uff58(p).unwrap();
    assert_eq!(recs.len(), 1);
    let expected = record(
        vec![20.0, 25.0],
        vec![c64::new(1e-3, -2e-4), c64::new(3e-3, 1e-4)],
    );
    let mut expected = expected;
    expected.id_lines = [
        "Hand-written FRF".into(),
        "NONE".into(),
        "NONE".into(),
        "NONE".into(),
        "NONE".into(),
    ];
    assert_eq!(recs[0], expected);
}

#[test]
fn writer_layout_matches_the_dataset_definition() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.uff");
    // The fixture was written by an independent formatter; ours must give the same text.
    let mut r = record(
        vec![20.0, 25.0],
        vec![c64::new(1e-3, -2e-4), c64::new(3e-3, 1e-4)],
    );
    r.id_lines = [
        "Hand-written FRF".into(),
        "NONE".into(),
        "NONE".into(),
        "NONE".into(),
        "NONE".into(),
    ];
    write_uff58(&p, &[r]).unwrap();
    let ours = std::fs::read_to_string(&p).unwrap();
    let fixture = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/frf_hand.uff"),
    )
    .unwrap();
    let trim = |s: &str| {
        s.lines()
            .map(|l| l.trim_end().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(trim(&ours), trim(&fixture));
}

#[test]
fn round_trip_keeps_13_significant_digits_of_the_ordinate() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rt.uff");
    let n = 200;
    // A lightly damped single-DOF accelerance, −ω²/(k − mω² + jcω), log-spaced from 1 to 100 Hz.
    let (m, c, k) = (2.0, 3.0, 5.0e4);
    let f: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(2.0 * i as f64 / (n - 1) as f64))
        .collect();
    let h: Vec<c64> = f
        .iter()
        .map(|&fh| {
            let w = 2.0 * std::f64::consts::PI * fh;
            c64::new(-w * w, 0.0) / c64::new(k - m * w * w, c * w)
        })
        .collect();
    let recs = vec![
        record(f.clone(), h.clone()),
        record(f[..3].to_vec(), h[..3].to_vec()),
    ];
    write_uff58(&p, &recs).unwrap();
    let back = read_uff58(&p).unwrap();
    assert_eq!(back.len(), 2);
    let mut worst_ord = 0.0f64;
    let mut worst_abs = 0.0f64;
    for (a, b) in back[0].values.iter().zip(&h) {
        worst_ord = worst_ord.max((a - b).norm() / b.norm());
    }
    for (a, b) in back[0].freq_hz.iter().zip(&f) {
        worst_abs = worst_abs.max((a - b).abs() / b);
    }
    println!("UFF-58 round trip: ordinate relative error {worst_ord:e}, abscissa {worst_abs:e}");
    // E20.12 holds 13 significant digits, E13.5 six.
    assert!(worst_ord < 1e-12, "ordinate relative error {worst_ord:e}");
    assert!(worst_abs <= 5e-6, "abscissa relative error {worst_abs:e}");
    assert_eq!(back[1].values.len(), 3);
}

#[test]
fn uff_writer_rejects_bad_records() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.uff");
    let e = write_uff58(&p, &[record(vec![1.0, 2.0], vec![c64::new(1.0, 0.0)])]).unwrap_err();
    assert!(
        e.to_string()
            .contains("record 1: 2 frequencies but 1 values"),
        "{e}"
    );
    let mut r = record(vec![1.0], vec![c64::new(f64::NAN, 0.0)]);
    let e = write_uff58(&p, &[r.clone()]).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    r.values = vec![c64::new(1.0, 0.0)];
    r.response_entity = "much too long".into();
    assert!(write_uff58(&p, &[r]).is_err());
    assert!(!p.exists());
}

#[test]
fn malformed_uff_names_the_line() {
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/frf_hand.uff"),
    )
    .unwrap();
    let bad = good.replace("  2.50000E+01", "  2.5000XE+01");
    let e = parse_uff58(&bad, Path::new("b.uff")).unwrap_err();
    assert_eq!(e.line(), Some(15), "{e}");
    let cut: String = good.lines().take(14).map(|l| format!("{l}\n")).collect();
    let e = parse_uff58(&cut, Path::new("b.uff")).unwrap_err();
    assert_eq!(e.line(), Some(15), "{e}");
    assert!(e.to_string().contains("file ends after 3 of 6"), "{e}");
}

#[test]
fn csv_quotes_text_and_keeps_every_bit() {
    let mut t = CsvTable::new(["omega_rad_s", "output", "input", "re", "im"]);
    let vals = [0.1, 1.0 / 3.0, 1e-300, -2.5e17, 5e-324, 157.07963267948966];
    for &v in &vals {
        t.rows.push(vec![
            CsvCell::Real(v),
            CsvCell::Text("ckpt1.az".into()),
            CsvCell::Text("hub \"fz\", vertical".into()),
            CsvCell::Real(-v),
            CsvCell::Int(-3),
        ]);
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.csv");
    write_csv(&p, &t).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("omega_rad_s,output,input,re,im"));
    for (line, &v) in lines.zip(&vals) {
        let (first, rest) = line.split_once(',').unwrap();
        assert_eq!(first.parse::<f64>().unwrap().to_bits(), v.to_bits());
        assert!(
            rest.starts_with("ckpt1.az,\"hub \"\"fz\"\", vertical\","),
            "{rest}"
        );
        assert!(rest.ends_with(",-3"));
    }
    t.rows.push(vec![CsvCell::Int(1)]);
    let e = write_csv(&p, &t).unwrap_err();
    assert!(
        e.to_string()
            .contains("row 7 has 1 cells but the header has 5 columns"),
        "{e}"
    );
}
