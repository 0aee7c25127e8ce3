//! DOF-map CSV: the fixture's known DOFs and every malformed kind with its line.

use std::path::Path;

use rotorvib_io::*;

#[test]
fn fixture_reads_in_row_order() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/dofmap.csv");
    assert_eq!(
        read_dof_map(p).unwrap(),
        vec![(101, 1), (101, 2), (101, 3), (205, 6)]
    );
}

#[test]
fn header_is_optional() {
    let m = parse_dof_map("7,4\n\n8,5\n", Path::new("m.csv")).unwrap();
    assert_eq!(m, vec![(7, 4), (8, 5)]);
    let m = parse_dof_map("GRID , COMP\r\n7,4\r\n", Path::new("m.csv")).unwrap();
    assert_eq!(m, vec![(7, 4)]);
}

fn fail(text: &str) -> (usize, String) {
    let e = parse_dof_map(text, Path::new("maps/dof.csv")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("maps/dof.csv: line "), "{msg}");
    (e.line().unwrap(), msg)
}

#[test]
fn malformed_maps_name_file_and_line() {
    let (l, m) = fail("grid,component\n1,1\n1,7\n");
    assert!(l == 3 && m.contains("component 7 is out of range"), "{m}");
    let (l, m) = fail("1,0\n");
    assert!(l == 1 && m.contains("component 0"), "{m}");
    let (l, m) = fail("grid,component\n# c\n1,1\n2,1\n1,1\n");
    assert!(
        l == 5 && m.contains("duplicate DOF grid 1 component 1 (first given on line 3)"),
        "{m}"
    );
    let (l, m) = fail("1,1\n2\n");
    assert!(l == 2 && m.contains("expected 2 fields"), "{m}");
    let (l, m) = fail("1,1\n2,1,3\n");
    assert!(l == 2 && m.contains("found 3"), "{m}");
    let (l, m) = fail("1,1\nx,1\n");
    assert!(l == 2 && m.contains("`x` is not a valid grid id"), "{m}");
    let (l, m) = fail("1,1\n2,2.5\n");
    assert!(l == 2 && m.contains("`2.5`"), "{m}");
    let (l, m) = fail("0,1\n");
    assert!(l == 1 && m.contains("grid id 0"), "{m}");
    let (l, m) = fail("grid,component\n");
    assert!(l == 1 && m.contains("empty"), "{m}");
    // A header is only accepted on the first data line.
    let (l, _) = fail("1,1\ngrid,component\n");
    assert_eq!(l, 2);
}
