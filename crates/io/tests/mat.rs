//! MATLAB Level 5 MAT-files: scipy-written fixtures (tests/data/mat/make_fixtures.py) against
//! the values scipy wrote next to them as Matrix Market, our writer's round trips, malformed
//! files, and (with ROTORVIB_PYTHON_CROSSCHECK=1) scipy.io.loadmat reading our files.

use std::path::{Path, PathBuf};

use faer::{Mat, c64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rotorvib_io::*;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/mat")
        .join(name)
}

fn same_bits(a: &Matrix, b: &Matrix) -> bool {
    let (ca, cb) = (a.to_complex(), b.to_complex());
    matches!(
        (a, b),
        (Matrix::Real(_), Matrix::Real(_)) | (Matrix::Complex(_), Matrix::Complex(_))
    ) && ca.nrows() == cb.nrows()
        && ca.ncols() == cb.ncols()
        && (0..ca.ncols()).all(|j| {
            (0..ca.nrows()).all(|i| {
                ca[(i, j)].re.to_bits() == cb[(i, j)].re.to_bits()
                    && ca[(i, j)].im.to_bits() == cb[(i, j)].im.to_bits()
            })
        })
}

fn reference(name: &str) -> Matrix {
    read_matrix_market(data(&format!("ref_{name}.mtx"))).unwrap()
}

fn get<'a>(vars: &'a [MatVariable], name: &str) -> &'a MatVariable {
    vars.iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
}

fn dense(v: &MatVariable) -> &Matrix {
    match &v.value {
        MatValue::Dense(m) => m,
        other => panic!("{} is not dense: {other:?}", v.name),
    }
}

#[test]
fn scipy_plant_files_read_exactly_compressed_and_not() {
    for file in ["plant_v6.mat", "plant_v7.mat"] {
        let vars = read_mat(data(file)).unwrap();
        let names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["A", "B", "C", "D"], "{file}");
        for n in ["A", "B", "C", "D"] {
            let m = read_mat_matrix(data(file), n).unwrap();
            assert!(same_bits(&m, &reference(n)), "{file}: {n}");
            assert!(same_bits(dense(get(&vars, n)), &m), "{file}: {n}");
            assert_eq!(get(&vars, n).class, MatClass::Double);
        }
        // The script's plant: M = diag(2, 1), K = [[500, -100], [-100, 100]], so the lower-left
        // block of A is -M⁻¹K and B's lower block is M⁻¹.
        let a = read_mat_matrix(data(file), "A")
            .unwrap()
            .into_real()
            .unwrap();
        assert_eq!(
            (a[(2, 0)], a[(2, 1)], a[(3, 0)], a[(3, 1)]),
            (-250.0, 50.0, 100.0, -100.0)
        );
        assert_eq!((a[(0, 2)], a[(1, 3)], a[(0, 3)]), (1.0, 1.0, 0.0));
        let b = read_mat_matrix(data(file), "B")
            .unwrap()
            .into_real()
            .unwrap();
        assert_eq!((b[(2, 0)], b[(3, 1)], b[(2, 1)]), (0.5, 1.0, 0.0));
    }
}

const NUMERIC: [&str; 11] = [
    "dbl", "sgl", "i32", "i16", "u8", "i64", "u64", "cplx", "logic", "spr", "spc",
];

#[test]
fn every_class_reads_equal_to_scipy_in_both_byte_orders() {
    let files = [
        "kinds_v6.mat",
        "kinds_v7.mat",
        "kinds_v6_be.mat",
        "kinds_v7_be.mat",
    ];
    let first = read_mat(data(files[0])).unwrap();
    for file in files {
        let vars = read_mat(data(file)).unwrap();
        // Nothing dropped: 12 numeric variables and 3 that are not.
        assert_eq!(vars.len(), 15, "{file}");
        for n in NUMERIC {
            let v = get(&vars, n);
            let m = match &v.value {
                MatValue::Dense(m) => m.clone(),
                MatValue::Sparse(s) => {
                    let r = read_matrix_market_sparse(data(&format!("ref_{n}.mtx"))).unwrap();
                    assert_eq!(s.compressed(), r.compressed(), "{file}: {n}");
                    s.to_dense()
                }
                other => panic!("{file}: {n} is {other:?}"),
            };
            assert!(same_bits(&m, &reference(n)), "{file}: {n}");
            assert!(
                same_bits(&read_mat_matrix(data(file), n).unwrap(), &m),
                "{file}: {n}"
            );
        }
        let class = |n: &str| get(&vars, n).class;
        assert_eq!(class("sgl"), MatClass::Single);
        assert_eq!(class("i32"), MatClass::Int32);
        assert_eq!(class("i64"), MatClass::Int64);
        assert_eq!(class("u64"), MatClass::UInt64);
        assert_eq!(class("spr"), MatClass::Sparse);
        assert!(get(&vars, "logic").logical);
        assert!(!get(&vars, "u8").logical);
        assert!(matches!(
            &get(&vars, "spc").value,
            MatValue::Sparse(SparseMatrix::Complex(_))
        ));
        // Known values, independent of the Matrix Market references.
        let i32m = dense(get(&vars, "i32")).as_real().unwrap().clone();
        assert_eq!(i32m[(0, 0)], -2147483648.0);
        assert_eq!(i32m[(0, 1)], 2147483647.0);
        assert_eq!(i32m[(1, 2)], 9.0);
        let i64m = dense(get(&vars, "i64")).as_real().unwrap().clone();
        assert_eq!(i64m[(0, 0)], 9007199254740992.0);
        let dbl = dense(get(&vars, "dbl")).as_real().unwrap().clone();
        assert_eq!(dbl[(1, 2)].to_bits(), (-0.0f64).to_bits());
        assert_eq!(dbl[(2, 4)], 5e-324);
        let cplx = dense(get(&vars, "cplx")).as_complex().unwrap().clone();
        assert_eq!(cplx[(0, 1)], c64::new(2.5, 0.0));
        let empty = dense(get(&vars, "empty"));
        assert_eq!((empty.nrows(), empty.ncols()), (0, 3));
        // Listed, not converted.
        assert_eq!(
            get(&vars, "notes").value,
            MatValue::NotNumeric(MatKind::Char)
        );
        assert_eq!(get(&vars, "notes").dims, vec![1, 21]);
        assert_eq!(
            get(&vars, "meta").value,
            MatValue::NotNumeric(MatKind::Struct {
                fields: vec!["blades".into(), "name".into(), "omega".into()]
            })
        );
        assert_eq!(
            get(&vars, "cellv").value,
            MatValue::NotNumeric(MatKind::Cell)
        );
        assert_eq!(get(&vars, "cellv").dims, vec![1, 2]);
        let e = read_mat_matrix(data(file), "meta").unwrap_err();
        assert!(matches!(e, IoError::NotNumeric { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("variable `meta` is a struct with fields blades, name, omega"),
            "{e}"
        );
        // The big-endian copies hold the same variables as the little-endian original.
        let strip = |v: &[MatVariable]| -> Vec<(String, MatValue)> {
            v.iter()
                .map(|x| (x.name.clone(), x.value.clone()))
                .collect()
        };
        assert_eq!(strip(&vars), strip(&first), "{file}");
    }
}

#[test]
fn missing_variable_lists_what_the_file_holds() {
    let e = read_mat_matrix(data("kinds_v7.mat"), "A").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, IoError::MatrixNotFound { .. }), "{msg}");
    assert!(msg.contains("kinds_v7.mat"), "{msg}");
    assert!(
        msg.contains("dbl, sgl, i32") && msg.contains("notes (char), meta (struct), cellv (cell)"),
        "{msg}"
    );
}

#[test]
fn one_dimensional_arrays_follow_oned_as() {
    let v = reference("v");
    let row = read_mat(data("oned_row.mat")).unwrap();
    assert_eq!(row[0].dims, vec![1, 5]);
    let r = dense(&row[0]).as_real().unwrap();
    let vr = v.as_real().unwrap();
    assert!((0..5).all(|k| r[(0, k)].to_bits() == vr[(k, 0)].to_bits()));
    let col = read_mat(data("oned_column.mat")).unwrap();
    assert_eq!(col[0].dims, vec![5, 1]);
    assert!(same_bits(dense(&col[0]), &v));
}

fn element_location(e: &IoError) -> (usize, u64, Option<u64>) {
    match e {
        IoError::Parse {
            location: Location::Element { index, offset },
            ..
        } => (*index, *offset, None),
        IoError::Parse {
            location:
                Location::CompressedElement {
                    index,
                    offset,
                    decompressed,
                },
            ..
        } => (*index as usize, *offset, Some(*decompressed)),
        other => panic!("not an element error: {other}"),
    }
}

#[test]
fn nd_nan_and_inexact_integers_are_refused_naming_the_variable() {
    let e = read_mat(data("nd.mat")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("variable `cube`") && msg.contains("3-D array (2×3×4)"),
        "{msg}"
    );
    assert!(msg.contains("nd.mat: data element 2"), "{msg}");
    let (index, offset, _) = element_location(&e);
    assert_eq!(index, 2);
    assert!(offset > 128, "{msg}");
    // The 2-D variable next to it is still readable.
    let ok = read_mat_matrix(data("nd.mat"), "ok").unwrap();
    assert!(same_bits(&ok, &Matrix::Real(Mat::identity(2, 2))));

    let e = read_mat(data("nan.mat")).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(
        e.parse_kind(),
        Some(ParseErrorKind::NonFinite { .. })
    ));
    assert!(
        msg.contains("variable `gap`: non-finite value `NaN at entry (1, 2)`"),
        "{msg}"
    );
    // The NaN is the second double of `gap`'s real part: its offset is 8 bytes past the first.
    let (_, off_nan, _) = element_location(&e);
    let bytes = std::fs::read(data("nan.mat")).unwrap();
    let at = off_nan as usize;
    assert!(f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()).is_nan());
    assert_eq!(
        f64::from_le_bytes(bytes[at - 8..at].try_into().unwrap()),
        1.0
    );
    let clean = read_mat_matrix(data("nan.mat"), "clean").unwrap();
    assert!(same_bits(&clean, &Matrix::Real(Mat::identity(2, 2))));

    let e = read_mat(data("bigint.mat")).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("variable `big`") && msg.contains("9007199254740993"),
        "{msg}"
    );
}

fn test_matrices() -> Vec<(String, Matrix)> {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut out = Vec::new();
    let mut specials = [
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        f64::MIN,
        1.0 / 3.0,
    ]
    .into_iter()
    .cycle();
    for (k, (r, c)) in [(4usize, 4usize), (1, 7), (6, 2), (0, 0), (0, 3), (3, 1)]
        .into_iter()
        .enumerate()
    {
        let re = Mat::from_fn(r, c, |_, _| {
            if rng.random_bool(0.3) {
                specials.next().unwrap()
            } else {
                rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-300..300))
            }
        });
        let name = if k % 2 == 0 {
            format!("M{k}")
        } else {
            format!("matrix_number_{k}")
        };
        if k % 3 == 1 {
            let im = Mat::from_fn(r, c, |_, _| rng.random_range(-1e5..1e5));
            out.push((
                name,
                Matrix::Complex(Mat::from_fn(r, c, |i, j| c64::new(re[(i, j)], im[(i, j)]))),
            ));
        } else {
            out.push((name, Matrix::Real(re)));
        }
    }
    out
}

#[test]
fn our_files_read_back_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rt.mat");
    let ms = test_matrices();
    let items: Vec<(&str, &Matrix)> = ms.iter().map(|(n, m)| (n.as_str(), m)).collect();
    write_mat(&p, &items).unwrap();
    let back = read_mat(&p).unwrap();
    assert_eq!(back.len(), ms.len());
    for ((n, m), v) in ms.iter().zip(&back) {
        assert_eq!(&v.name, n);
        assert_eq!(v.dims, vec![m.nrows(), m.ncols()]);
        assert!(same_bits(dense(v), m), "{n}");
        assert!(same_bits(&read_mat_matrix(&p, n).unwrap(), m), "{n}");
    }
    // Every element's byte count is a multiple of 8, as the format requires inside a file.
    let bytes = std::fs::read(&p).unwrap();
    assert_eq!(bytes.len() % 8, 0);
}

#[test]
fn the_writer_refuses_what_matlab_could_not_load() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.mat");
    let one = Matrix::Real(Mat::identity(1, 1));
    for bad in ["", "1A", "a b", "x-y", "é", &"a".repeat(64)] {
        let e = write_mat(&p, &[(bad, &one)]).unwrap_err();
        assert!(e.to_string().contains("not a MATLAB identifier"), "{e}");
    }
    let e = write_mat(&p, &[("A", &one), ("A", &one)]).unwrap_err();
    assert!(e.to_string().contains("`A` is given twice"), "{e}");
    let inf = Matrix::Complex(Mat::from_fn(2, 2, |i, j| {
        c64::new(0.0, if (i, j) == (1, 0) { f64::INFINITY } else { 0.0 })
    }));
    let e = write_mat(&p, &[("Z", &inf)]).unwrap_err();
    assert!(e.to_string().contains("`Z`: entry (2, 1)"), "{e}");
    assert!(!p.exists(), "nothing is written when refused");
}

fn parse_err(bytes: &[u8]) -> IoError {
    parse_mat(bytes, Path::new("bad.mat")).unwrap_err()
}

#[test]
fn malformed_files_name_the_byte() {
    let good = std::fs::read(data("plant_v6.mat")).unwrap();
    let header_byte = |e: &IoError| match e {
        IoError::Parse {
            location: Location::Byte(b),
            ..
        } => *b,
        other => panic!("not a header error: {other}"),
    };

    // A header cut short.
    let e = parse_err(&good[..100]);
    assert_eq!(header_byte(&e), 100);
    assert!(e.to_string().contains("100 of 128 header bytes"), "{e}");
    // Bad endian indicator and version.
    let mut b = good.clone();
    b[126..128].copy_from_slice(b"XY");
    let e = parse_err(&b);
    assert_eq!(header_byte(&e), 126);
    assert!(e.to_string().contains("endian indicator `XY`"), "{e}");
    let mut b = good.clone();
    b[124] = 0x03;
    let e = parse_err(&b);
    assert_eq!(header_byte(&e), 124);
    assert!(e.to_string().contains("MAT-file version `0x0103"), "{e}");
    // v7.3 (HDF5) by its header text and by its version; v4 by its first bytes.
    let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".to_vec();
    v73.resize(116, b' ');
    v73.extend_from_slice(&[0; 8]);
    v73.extend_from_slice(&[0x00, 0x02]);
    v73.extend_from_slice(b"IM");
    v73.resize(512, 0);
    v73.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    let e = parse_err(&v73);
    assert!(matches!(e.parse_kind(), Some(ParseErrorKind::MatV73)));
    assert!(
        e.to_string().contains("'-v7'") && e.to_string().contains("scipy.io.savemat"),
        "{e}"
    );
    let mut b = good.clone();
    b[..10].copy_from_slice(b"MATLAB 9.9");
    b[124..126].copy_from_slice(&[0x00, 0x02]);
    assert!(matches!(
        parse_err(&b).parse_kind(),
        Some(ParseErrorKind::MatV73)
    ));
    let e = parse_err(&[0, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0]);
    assert!(matches!(e.parse_kind(), Some(ParseErrorKind::MatV4)), "{e}");
    assert!(matches!(
        parse_err(&[]).parse_kind(),
        Some(ParseErrorKind::Empty)
    ));

    // A file cut inside its second variable: the error is in element 2, at a byte of the file.
    let vars = parse_mat(&good, Path::new("g.mat")).unwrap();
    let second = vars[1].offset as usize;
    let e = parse_err(&good[..second + 40]);
    let (index, offset, inner) = element_location(&e);
    assert_eq!((index, inner), (2, None));
    assert_eq!(offset as usize, second, "{e}");
    assert!(e.to_string().contains("remain"), "{e}");
    // A tag whose byte count runs past the end of the file.
    let mut b = good.clone();
    b[132..136].copy_from_slice(&0x00ff_ffffu32.to_le_bytes());
    let e = parse_err(&b);
    assert_eq!(element_location(&e), (1, 128, None));
    assert!(
        e.to_string().contains(
            "bad.mat: data element 1, byte 128: data element tag declares 16777215 bytes"
        ),
        "{e}"
    );
    // A sub-element tag running past its miMATRIX.
    let mut b = good.clone();
    b[140..144].copy_from_slice(&4000u32.to_le_bytes()); // the array flags' byte count
    let e = parse_err(&b);
    assert_eq!(element_location(&e), (1, 136, None));
    // An unknown top-level data type.
    let mut b = good.clone();
    b[128] = 3;
    let e = parse_err(&b);
    assert!(
        e.to_string().contains("top-level data element of type 3"),
        "{e}"
    );

    // A corrupt compressed stream, and one whose checksum is wrong.
    let z = std::fs::read(data("plant_v7.mat")).unwrap();
    let mut b = z.clone();
    for k in 138..150 {
        b[k] ^= 0x5a;
    }
    let e = parse_err(&b);
    assert!(
        matches!(e.parse_kind(), Some(ParseErrorKind::BadCompressed { .. })),
        "{e}"
    );
    assert_eq!(element_location(&e).1, 128, "{e}");
    let zvars = parse_mat(&z, Path::new("z.mat")).unwrap();
    let end1 = zvars[1].offset as usize; // the first element's zlib stream ends at its adler-32
    let mut b = z.clone();
    b[end1 - 1] ^= 1;
    let e = parse_err(&b);
    assert!(
        matches!(e.parse_kind(), Some(ParseErrorKind::BadCompressed { .. })),
        "{e}"
    );
    // Inside a compressed element the offset is that of the decompressed data: the same
    // bad class code gives byte 144 of the uncompressed file and byte 16 of the element's
    // decompressed data (its tag starts at 128).
    let n = u32::from_le_bytes(good[132..136].try_into().unwrap()) as usize;
    let mut elem = good[128..136 + n].to_vec();
    elem[16] = 99;
    let mut plain = good[..128].to_vec();
    plain.extend_from_slice(&elem);
    let e = parse_err(&plain);
    assert_eq!(element_location(&e), (1, 144, None), "{e}");
    assert!(
        e.to_string().contains("array class 99 is out of range"),
        "{e}"
    );
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(&mut enc, &elem).unwrap();
    let zdata = enc.finish().unwrap();
    let mut packed = good[..128].to_vec();
    packed.extend_from_slice(&15u32.to_le_bytes());
    packed.extend_from_slice(&(zdata.len() as u32).to_le_bytes());
    packed.extend_from_slice(&zdata);
    let e = parse_err(&packed);
    assert_eq!(element_location(&e), (1, 128, Some(16)), "{e}");
    assert!(
        e.to_string().contains(
            "data element 1 (compressed, tag at byte 128), byte 16 of its decompressed data"
        ),
        "{e}"
    );
    // Unpatched, the hand-compressed element reads like the original.
    elem[16] = good[144];
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    std::io::Write::write_all(&mut enc, &elem).unwrap();
    let zdata = enc.finish().unwrap();
    let mut packed = good[..128].to_vec();
    packed.extend_from_slice(&15u32.to_le_bytes());
    packed.extend_from_slice(&(zdata.len() as u32).to_le_bytes());
    packed.extend_from_slice(&zdata);
    let back = parse_mat(&packed, Path::new("p.mat")).unwrap();
    assert_eq!(back[0].value, MatValue::Dense(reference("A")));
}

fn corrupt(rng: &mut ChaCha8Rng, good: &[u8]) -> Vec<u8> {
    let mut b = good.to_vec();
    match rng.random_range(0..4) {
        0 => b.truncate(rng.random_range(0..good.len())),
        1 => {
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
        }
        2 => {
            // A tag's byte count or type word: the structural fields.
            let i = rng.random_range(128..b.len()) & !3;
            let v: u32 = match rng.random_range(0..3) {
                0 => rng.random(),
                1 => rng.random_range(0..20),
                _ => rng.random_range(0..4096),
            };
            let end = (i + 4).min(b.len());
            b[i..end].copy_from_slice(&v.to_le_bytes()[..end - i]);
        }
        _ => {
            let i = rng.random_range(0..b.len());
            b.remove(i);
        }
    }
    b
}

#[test]
fn corrupted_mat_files_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ours.mat");
    let ms = test_matrices();
    let items: Vec<(&str, &Matrix)> = ms.iter().map(|(n, m)| (n.as_str(), m)).collect();
    write_mat(&p, &items).unwrap();
    let mut files = vec![std::fs::read(&p).unwrap()];
    for f in [
        "plant_v6.mat",
        "plant_v7.mat",
        "kinds_v6.mat",
        "kinds_v7.mat",
        "kinds_v6_be.mat",
        "kinds_v7_be.mat",
        "matlab/testsparsecomplex_6.1_SOL2.mat",
        "matlab/teststruct_7.4_GLNX86.mat",
        "matlab/parabola.mat",
        "matlab/logical_sparse.mat",
    ] {
        files.push(std::fs::read(data(f)).unwrap());
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut errors = 0;
    for k in 0..6000 {
        let bad = corrupt(&mut rng, &files[k % files.len()]);
        match parse_mat(&bad, Path::new("fuzz.mat")) {
            Err(e) => {
                errors += 1;
                // Every error names the file and a place.
                let msg = e.to_string();
                assert!(msg.starts_with("fuzz.mat: "), "{msg}");
                assert!(msg.contains("byte"), "{msg}");
            }
            Ok(vars) => assert!(!vars.is_empty() || bad.len() <= 135),
        }
    }
    assert!(
        errors > 3000,
        "only {errors} of 6000 corrupted files were rejected"
    );
}

#[test]
fn scipy_reads_our_files_equal() {
    if std::env::var("ROTORVIB_PYTHON_CROSSCHECK").as_deref() != Ok("1") {
        println!(
            "skipped: set ROTORVIB_PYTHON_CROSSCHECK=1 (with scipy installed) to check our MAT-files with scipy.io.loadmat"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ms = test_matrices();
    let items: Vec<(&str, &Matrix)> = ms.iter().map(|(n, m)| (n.as_str(), m)).collect();
    write_mat(d.join("ours.mat"), &items).unwrap();
    // The reference is the IEEE bits in hex (column-major, real then imaginary part), so that
    // no decimal parser stands between the two readings.
    let mut names = Vec::new();
    for (n, m) in &ms {
        let c = m.to_complex();
        let complex = matches!(m, Matrix::Complex(_));
        let mut text = format!("{} {} {}\n", m.nrows(), m.ncols(), complex as u8);
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                text += &format!("{:016x}", c[(i, j)].re.to_bits());
                if complex {
                    text += &format!(" {:016x}", c[(i, j)].im.to_bits());
                }
                text.push('\n');
            }
        }
        std::fs::write(d.join(format!("{n}.bits")), text).unwrap();
        names.push(n.clone());
    }
    let script = r#"
import sys, numpy as np, scipy.io
d, names = sys.argv[1], sys.argv[2].split(",")
got = scipy.io.loadmat(d + "/ours.mat")
for n in names:
    lines = open(d + "/" + n + ".bits").read().split("\n")
    r, c, cplx = map(int, lines[0].split())
    vals = [[int(w, 16) for w in ln.split()] for ln in lines[1:1 + r * c]]
    a = got[n]
    assert a.shape == (r, c), (n, a.shape, (r, c))
    assert a.dtype == (np.complex128 if cplx else np.float64), (n, a.dtype)
    flat = a.ravel(order="F")
    for k, v in enumerate(vals):
        x = flat[k]
        assert np.float64(x.real).view(np.uint64) == v[0], (n, k, x, v)
        if cplx:
            assert np.float64(x.imag).view(np.uint64) == v[1], (n, k, x, v)
print("scipy.io.loadmat read", len(names), "matrices equal to ours bit for bit")
"#;
    let out =
        std::process::Command::new(std::env::var("PYTHON").unwrap_or_else(|_| "python3".into()))
            .arg("-c")
            .arg(script)
            .arg(d)
            .arg(names.join(","))
            .output()
            .expect("python3 runs");
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(
        out.status.success(),
        "scipy failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A sub-element with its 8-byte tag and padding (little-endian).
fn sub(ty: u32, data: &[u8]) -> Vec<u8> {
    let mut out = ty.to_le_bytes().to_vec();
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().div_ceil(8) * 8, 0);
    out
}

fn i32s(v: &[i32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f64s(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A file with one hand-made sparse variable `S` (class 5): dims, ir, jc, pr.
fn sparse_file(dims: [i32; 2], ir: &[i32], jc: &[i32], pr: &[f64]) -> Vec<u8> {
    let mut body = sub(6, &i32s(&[5, 0]));
    body.extend(sub(5, &i32s(&dims)));
    body.extend(sub(1, b"S"));
    body.extend(sub(5, &i32s(ir)));
    body.extend(sub(5, &i32s(jc)));
    body.extend(sub(9, &f64s(pr)));
    let mut file = std::fs::read(data("plant_v6.mat")).unwrap()[..128].to_vec();
    file.extend(sub(14, &body));
    file
}

#[test]
fn hand_made_sparse_variables_are_checked() {
    // A valid 3×2 matrix [[0, 4], [1.5, 0], [0, -2]]; ir is longer than jc's count, as MATLAB
    // writes it when nzmax exceeds the number of entries.
    let good = sparse_file([3, 2], &[1, 0, 2, 0], &[0, 1, 3], &[1.5, 4.0, -2.0]);
    let vars = parse_mat(&good, Path::new("s.mat")).unwrap();
    let MatValue::Sparse(SparseMatrix::Real(t)) = &vars[0].value else {
        panic!("{:?}", vars[0].value)
    };
    assert_eq!(t.entries, vec![(1, 0, 1.5), (0, 1, 4.0), (2, 1, -2.0)]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.mat");
    std::fs::write(&p, &good).unwrap();
    let m = read_mat_matrix(&p, "S").unwrap().into_real().unwrap();
    assert_eq!(
        (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(2, 1)]),
        (0.0, 4.0, 1.5, -2.0)
    );

    let msg = |b: &[u8]| parse_err(b).to_string();
    let e = msg(&sparse_file(
        [3, 2],
        &[1, 3, 2],
        &[0, 1, 3],
        &[1.5, 4.0, -2.0],
    ));
    assert!(e.contains("variable `S`: row index 4 outside 1..=3"), "{e}");
    let e = msg(&sparse_file(
        [3, 2],
        &[1, 0, 2],
        &[0, 2, 1],
        &[1.5, 4.0, -2.0],
    ));
    assert!(e.contains("jc decreases from 2 to 1 at column 2"), "{e}");
    let e = msg(&sparse_file([3, 2], &[1, 0, 2], &[0, 1, 3], &[1.5, 4.0]));
    assert!(e.contains("pr holds 2 values, jc counts 3 entries"), "{e}");
    let e = msg(&sparse_file(
        [3, 3],
        &[1, 0, 2],
        &[0, 1, 3],
        &[1.5, 4.0, -2.0],
    ));
    assert!(
        e.contains("jc holds 3 column starts, 3 columns need 4"),
        "{e}"
    );
    let e = msg(&sparse_file([3, 2], &[1], &[0, 1, 3], &[1.5, 4.0, -2.0]));
    assert!(
        e.contains("jc counts 3 entries but ir holds 1 row indices"),
        "{e}"
    );

    // 2³⁰ × 1 is fine as triplets but beyond DENSE_LIMIT as a dense matrix.
    let tall = sparse_file([1 << 30, 1], &[5], &[0, 1], &[7.0]);
    std::fs::write(&p, &tall).unwrap();
    let vars = read_mat(&p).unwrap();
    assert_eq!(vars[0].dims, vec![1 << 30, 1]);
    let e = read_mat_matrix(&p, "S").unwrap_err();
    assert!(matches!(e, IoError::TooLargeForDense { .. }), "{e}");
}

#[test]
fn matlab_written_files_read_equal_to_scipy() {
    // Files written by MATLAB itself (copied from scipy's test data; see make_fixtures.py),
    // against scipy.io.loadmat's reading of them. The SOL2 files are big-endian (MATLAB 6.1 on
    // Solaris), the GLNX86 7.4 ones compressed.
    let dir = data("matlab");
    let mut refs: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.starts_with("ref_"))
        .collect();
    refs.sort();
    assert_eq!(refs.len(), 16);
    let mut checked = 0;
    for file in [
        "testdouble_6.1_SOL2",
        "testdouble_7.4_GLNX86",
        "testcomplex_6.1_SOL2",
        "testcomplex_7.4_GLNX86",
        "testmatrix_6.1_SOL2",
        "testmatrix_7.4_GLNX86",
        "testsparse_6.1_SOL2",
        "testsparse_7.4_GLNX86",
        "testsparsecomplex_6.1_SOL2",
        "testsparsecomplex_7.4_GLNX86",
        "testsparsefloat_7.4_GLNX86",
        "testmulti_7.4_GLNX86",
        "testbool_8_WIN64",
        "logical_sparse",
        "miuint32_for_miint32",
    ] {
        let p = dir.join(format!("{file}.mat"));
        let vars = read_mat(&p).unwrap_or_else(|e| panic!("{e}"));
        for v in &vars {
            let r = read_matrix_market(dir.join(format!("ref_{file}_{}.mtx", v.name))).unwrap();
            let m = match &v.value {
                MatValue::Dense(m) => m.clone(),
                MatValue::Sparse(s) => s.to_dense(),
                other => panic!("{file}: {} is {other:?}", v.name),
            };
            assert!(same_bits(&m, &r), "{file}: {}", v.name);
            checked += 1;
        }
    }
    assert_eq!(checked, refs.len());
    // MATLAB's testdouble is 0:π/4:2π.
    let d = read_mat_matrix(dir.join("testdouble_6.1_SOL2.mat"), "testdouble").unwrap();
    let d = d.as_real().unwrap();
    assert_eq!(d.ncols(), 9);
    for k in 0..9 {
        assert!((d[(0, k)] - k as f64 * std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }
    assert!(
        read_mat(dir.join("logical_sparse.mat")).unwrap()[0].logical,
        "logical flag"
    );

    // Not numeric: listed with their kind.
    let kind = |f: &str| {
        let v = read_mat(dir.join(f)).unwrap();
        v.into_iter().map(|x| (x.name, x.value)).collect::<Vec<_>>()
    };
    assert_eq!(
        kind("teststruct_7.4_GLNX86.mat"),
        vec![(
            "teststruct".to_string(),
            MatValue::NotNumeric(MatKind::Struct {
                fields: vec![
                    "stringfield".into(),
                    "doublefield".into(),
                    "complexfield".into()
                ]
            })
        )]
    );
    let obj = kind("testobject_7.4_GLNX86.mat");
    assert!(matches!(
        &obj[0].1,
        MatValue::NotNumeric(MatKind::Object { class_name, fields })
            if class_name == "inline" && fields[0] == "expr"
    ));
    assert_eq!(
        kind("testfunc_7.4_GLNX86.mat")[0].1,
        MatValue::NotNumeric(MatKind::FunctionHandle)
    );
    let parabola = kind("parabola.mat");
    assert_eq!(parabola.len(), 2);
    assert_eq!(parabola[1].1, MatValue::NotNumeric(MatKind::Subsystem));
    assert_eq!(
        kind("teststring_6.1_SOL2.mat")[0].1,
        MatValue::NotNumeric(MatKind::Char)
    );
    assert_eq!(
        kind("testcell_7.4_GLNX86.mat")[0].1,
        MatValue::NotNumeric(MatKind::Cell)
    );

    // Refused, each with its reason.
    let err = |f: &str| read_mat(dir.join(f)).unwrap_err();
    assert!(matches!(
        err("testhdf5_7.4_GLNX86.mat").parse_kind(),
        Some(ParseErrorKind::MatV73)
    ));
    assert!(matches!(
        err("testdouble_4.2c_SOL2.mat").parse_kind(),
        Some(ParseErrorKind::MatV4)
    ));
    let e = err("test3dmatrix_7.4_GLNX86.mat").to_string();
    assert!(
        e.contains("variable `test3dmatrix`: a 3-D array (2×3×4)"),
        "{e}"
    );
    assert!(matches!(
        err("corrupted_zlib_checksum.mat").parse_kind(),
        Some(ParseErrorKind::BadCompressed { .. })
    ));
    let e = err("bad_miuint32.mat").to_string();
    assert!(e.contains("dimension 2147483649 is outside"), "{e}");
}
