//! Named-signal interconnection: block matrices built by hand, the positional connections of
//! interconnect.rs, and products of frequency responses computed independently.

use faer::{Mat, c64};
use rotorvib_ss::signals::*;
use rotorvib_ss::synth::SplitMix64;
use rotorvib_ss::*;

fn rand_mat(r: usize, c: usize, rng: &mut SplitMix64) -> Mat<f64> {
    Mat::from_fn(r, c, |_, _| rng.normal())
}

/// A random stable system (A = random − shift·I) with the given channels.
fn random_sys(n: usize, ins: Vec<Channel>, outs: Vec<Channel>, seed: u64) -> StateSpace {
    let mut rng = SplitMix64::new(seed);
    let (m, p) = (ins.len(), outs.len());
    let mut a = rand_mat(n, n, &mut rng);
    for i in 0..n {
        a[(i, i)] -= 4.0;
    }
    StateSpace::new(
        a,
        rand_mat(n, m, &mut rng),
        rand_mat(p, n, &mut rng),
        rand_mat(p, m, &mut rng),
        ins,
        outs,
    )
    .unwrap()
}

fn mul(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), b.ncols(), |i, j| {
        (0..a.ncols()).map(|k| a[(i, k)] * b[(k, j)]).sum()
    })
}

fn cmul(a: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
    Mat::from_fn(a.nrows(), b.ncols(), |i, j| {
        (0..a.ncols()).map(|k| a[(i, k)] * b[(k, j)]).sum()
    })
}

fn frf(sys: &StateSpace, w: f64) -> Mat<c64> {
    FrequencyResponse::prepare(sys, &FrfOptions::forced(FrfPath::DenseLu))
        .unwrap()
        .eval(w)
        .unwrap()
}

fn max_rel_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let scale = (0..b.nrows())
        .flat_map(|i| (0..b.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| b[(i, j)].abs())
        .fold(1e-300, f64::max);
    (0..a.nrows())
        .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| (a[(i, j)] - b[(i, j)]).abs())
        .fold(0.0, f64::max)
        / scale
}

fn max_rel_diff_c(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
    let scale = (0..b.nrows())
        .flat_map(|i| (0..b.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| b[(i, j)].norm())
        .fold(1e-300, f64::max);
    (0..a.nrows())
        .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| (a[(i, j)] - b[(i, j)]).norm())
        .fold(0.0, f64::max)
        / scale
}

/// Three blocks in a chain joined by names: actuator (2 commands → 2 forces), structure
/// (2 forces → 3 displacements), sensor filter (3 displacements → 2 readings), all with D ≠ 0.
fn chain() -> (StateSpace, StateSpace, StateSpace) {
    let s1 = random_sys(
        2,
        Channel::numbered("cmd", 2, Quantity::Signal),
        Channel::numbered("f", 2, Quantity::Force),
        1,
    );
    let s2 = random_sys(
        4,
        Channel::numbered("f", 2, Quantity::Force),
        Channel::numbered("x", 3, Quantity::Displacement),
        2,
    );
    let s3 = random_sys(
        3,
        Channel::numbered("x", 3, Quantity::Displacement),
        Channel::numbered("z", 2, Quantity::Signal),
        3,
    );
    (s1, s2, s3)
}

#[test]
fn three_block_chain_equals_hand_built_block_matrices() {
    let (s1, s2, s3) = chain();
    let ic = interconnect(&InterconnectSpec::by_name(vec![
        Subsystem::new("act", s1.clone()),
        Subsystem::new("str", s2.clone()),
        Subsystem::new("sen", s3.clone()),
    ]))
    .unwrap();
    let g = &ic.plant;
    let (n1, n2, n3) = (2, 4, 3);
    let n = n1 + n2 + n3;
    // A = [[A1, 0, 0], [B2C1, A2, 0], [B3D2C1, B3C2, A3]]
    let mut a = Mat::<f64>::zeros(n, n);
    let put = |m: &mut Mat<f64>, r: usize, c: usize, b: &Mat<f64>| {
        for i in 0..b.nrows() {
            for j in 0..b.ncols() {
                m[(r + i, c + j)] = b[(i, j)];
            }
        }
    };
    put(&mut a, 0, 0, s1.a());
    put(&mut a, n1, 0, &mul(s2.b(), s1.c()));
    put(&mut a, n1, n1, s2.a());
    put(&mut a, n1 + n2, 0, &mul(&mul(s3.b(), s2.d()), s1.c()));
    put(&mut a, n1 + n2, n1, &mul(s3.b(), s2.c()));
    put(&mut a, n1 + n2, n1 + n2, s3.a());
    let mut b = Mat::<f64>::zeros(n, 2);
    put(&mut b, 0, 0, s1.b());
    put(&mut b, n1, 0, &mul(s2.b(), s1.d()));
    put(&mut b, n1 + n2, 0, &mul(&mul(s3.b(), s2.d()), s1.d()));
    let mut c = Mat::<f64>::zeros(2, n);
    put(&mut c, 0, 0, &mul(&mul(s3.d(), s2.d()), s1.c()));
    put(&mut c, 0, n1, &mul(s3.d(), s2.c()));
    put(&mut c, 0, n1 + n2, s3.c());
    let d = mul(&mul(s3.d(), s2.d()), s1.d());
    let errs = [
        max_rel_diff(g.a(), &a),
        max_rel_diff(g.b(), &b),
        max_rel_diff(g.c(), &c),
        max_rel_diff(g.d(), &d),
    ];
    println!("three-block chain vs hand-built blocks: {errs:?}");
    for e in errs {
        assert!(e < 1e-14, "{errs:?}");
    }
    let names: Vec<&str> = g.inputs().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["cmd1", "cmd2"]);
    let names: Vec<&str> = g.outputs().iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["z1", "z2"]);
    assert_eq!(ic.links.len(), 5);
    assert_eq!(ic.states_of("str"), Some(2..6));
}

#[test]
fn chain_equals_series_and_product_of_responses() {
    let (s1, s2, s3) = chain();
    let ic = interconnect(&InterconnectSpec::by_name(vec![
        Subsystem::new("act", s1.clone()),
        Subsystem::new("str", s2.clone()),
        Subsystem::new("sen", s3.clone()),
    ]))
    .unwrap();
    let ser = series(&series(&s1, &s2).unwrap(), &s3).unwrap();
    let e = [
        max_rel_diff(ic.plant.a(), ser.a()),
        max_rel_diff(ic.plant.b(), ser.b()),
        max_rel_diff(ic.plant.c(), ser.c()),
        max_rel_diff(ic.plant.d(), ser.d()),
    ];
    println!("named chain vs series(): {e:?}");
    assert!(e.iter().all(|&x| x < 1e-14), "{e:?}");
    let mut rng = SplitMix64::new(77);
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        let w = 10f64.powf(rng.range(-1.0, 2.0));
        let prod = cmul(&frf(&s3, w), &cmul(&frf(&s2, w), &frf(&s1, w)));
        worst = worst.max(max_rel_diff_c(&frf(&ic.plant, w), &prod));
    }
    println!("named chain vs G3 G2 G1 at 8 random ω: {worst:.3e}");
    assert!(worst < 1e-11);
}

#[test]
fn negative_feedback_through_a_sum_equals_feedback() {
    // Plant G (force in, displacement out, D = 0), controller K (displacement in, force out,
    // D ≠ 0). u = r − K y through a declared sum on the plant input.
    let g = random_sys(
        4,
        vec![Channel::new("u", Quantity::Force)],
        vec![Channel::new("y", Quantity::Displacement)],
        11,
    );
    let (a, b, c, _, i, o) = g.into_parts();
    let g = StateSpace::new(a, b, c, Mat::zeros(1, 1), i, o).unwrap();
    let k = random_sys(
        2,
        vec![Channel::new("y", Quantity::Displacement)],
        vec![Channel::new("fk", Quantity::Force)],
        12,
    );
    let spec = InterconnectSpec {
        subsystems: vec![
            Subsystem::new("g", g.clone()),
            Subsystem::new("k", k.clone()),
        ],
        connections: vec![Connection::with_gain("k.fk", "g.u", -1.0)],
        sums: vec!["g.u".into()],
        implicit: ImplicitConnections::ByName,
        algebraic_loops: AlgebraicLoopPolicy::Reject,
        inputs: Some(vec!["g.u".into()]),
        outputs: Some(vec!["g.y".into()]),
    };
    let ic = interconnect(&spec).unwrap();
    let fb = feedback(&g, &k, FeedbackSign::Negative).unwrap();
    let e = [
        max_rel_diff(ic.plant.a(), fb.a()),
        max_rel_diff(ic.plant.b(), fb.b()),
        max_rel_diff(ic.plant.c(), fb.c()),
        max_rel_diff(ic.plant.d(), fb.d()),
    ];
    println!("named feedback vs feedback(): {e:?}");
    assert!(e.iter().all(|&x| x < 1e-13), "{e:?}");
    // And against (I + G K)⁻¹ G at random ω.
    let mut rng = SplitMix64::new(5);
    let mut worst: f64 = 0.0;
    for _ in 0..6 {
        let w = 10f64.powf(rng.range(-1.0, 1.5));
        let (gg, kk) = (frf(&g, w)[(0, 0)], frf(&k, w)[(0, 0)]);
        let t = gg / (c64::new(1.0, 0.0) + gg * kk);
        let got = frf(&ic.plant, w)[(0, 0)];
        worst = worst.max((got - t).norm() / t.norm());
    }
    println!("named feedback vs G/(1 + GK) at 6 random ω: {worst:.3e}");
    assert!(worst < 1e-11);
}

fn static_sys(ins: &[(&str, Quantity)], outs: &[(&str, Quantity)], d: Mat<f64>) -> StateSpace {
    StateSpace::new(
        Mat::zeros(0, 0),
        Mat::zeros(0, ins.len()),
        Mat::zeros(outs.len(), 0),
        d,
        ins.iter().map(|&(n, q)| Channel::new(n, q)).collect(),
        outs.iter().map(|&(n, q)| Channel::new(n, q)).collect(),
    )
    .unwrap()
}

fn loop_spec(db: f64, policy: AlgebraicLoopPolicy) -> InterconnectSpec {
    // a: y = r + 2 e (feedthrough), b: e = db · y (feedthrough): a cycle a.e → a.y → b.y → b.e.
    let mut da = Mat::zeros(1, 2);
    da[(0, 0)] = 1.0;
    da[(0, 1)] = 2.0;
    let a = static_sys(
        &[("r", Quantity::Signal), ("e", Quantity::Signal)],
        &[("y", Quantity::Signal)],
        da,
    );
    let mut dbm = Mat::zeros(1, 1);
    dbm[(0, 0)] = db;
    let b = static_sys(&[("y", Quantity::Signal)], &[("e", Quantity::Signal)], dbm);
    let mut spec = InterconnectSpec::by_name(vec![Subsystem::new("a", a), Subsystem::new("b", b)]);
    spec.algebraic_loops = policy;
    spec.outputs = Some(vec!["a.y".into()]);
    spec
}

#[test]
fn algebraic_loop_is_an_error_naming_the_signals() {
    let err = interconnect(&loop_spec(0.25, AlgebraicLoopPolicy::Reject)).unwrap_err();
    let SignalError::AlgebraicLoop { signals } = &err else {
        panic!("expected an algebraic loop, got {err}");
    };
    for s in ["a.e", "a.y", "b.y", "b.e"] {
        assert!(signals.iter().any(|x| x == s), "{signals:?} lacks {s}");
    }
    let msg = err.to_string();
    println!("{msg}");
    assert!(
        msg.starts_with("algebraic loop through ") && msg.contains("a.y") && msg.contains("b.e")
    );
}

#[test]
fn well_posed_algebraic_loop_is_solved_on_request_and_ill_posed_refused() {
    // y = r + 2·0.25·y  ⇒  y = 2 r.
    let ic = interconnect(&loop_spec(0.25, AlgebraicLoopPolicy::SolveWellPosed)).unwrap();
    assert_eq!(ic.solved_loops.len(), 1);
    assert!((ic.plant.d()[(0, 0)] - 2.0).abs() < 1e-15);
    // y = r + 2·0.5·y is singular.
    let err = interconnect(&loop_spec(0.5, AlgebraicLoopPolicy::SolveWellPosed)).unwrap_err();
    assert!(
        matches!(&err, SignalError::IllPosedLoop { signals, .. } if signals.iter().any(|s| s == "b.e")),
        "{err}"
    );
}

#[test]
fn doubly_driven_input_is_an_error_unless_declared_a_sum() {
    let mut d1 = Mat::zeros(1, 1);
    d1[(0, 0)] = 3.0;
    let mut d2 = Mat::zeros(1, 1);
    d2[(0, 0)] = 5.0;
    let s1 = static_sys(&[("c1", Quantity::Signal)], &[("f", Quantity::Force)], d1);
    let s2 = static_sys(&[("c2", Quantity::Signal)], &[("f", Quantity::Force)], d2);
    let body = random_sys(
        2,
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x", Quantity::Displacement)],
        21,
    );
    let subs = vec![
        Subsystem::new("m1", s1),
        Subsystem::new("m2", s2),
        Subsystem::new("body", body.clone()),
    ];
    let err = interconnect(&InterconnectSpec::by_name(subs.clone())).unwrap_err();
    match &err {
        SignalError::DrivenTwice { input, drivers } => {
            assert_eq!(input, "body.f");
            assert_eq!(drivers, &["m1.f".to_string(), "m2.f".to_string()]);
        }
        other => panic!("expected DrivenTwice, got {other}"),
    }
    println!("{err}");
    // Declared a sum: x = G (3 c1 + 5 c2).
    let mut spec = InterconnectSpec::by_name(subs);
    spec.sums = vec!["body.f".into()];
    let ic = interconnect(&spec).unwrap();
    let w = 1.7;
    let g = frf(&body, w)[(0, 0)];
    let got = frf(&ic.plant, w);
    assert!((got[(0, 0)] - g * 3.0).norm() < 1e-13 * g.norm());
    assert!((got[(0, 1)] - g * 5.0).norm() < 1e-13 * g.norm());
}

#[test]
fn quantity_mismatch_names_both_signals_and_units() {
    let s1 = static_sys(
        &[("c", Quantity::Signal)],
        &[("hub.a", Quantity::Force)],
        Mat::identity(1, 1),
    );
    let s2 = random_sys(
        2,
        vec![Channel::new("hub.a", Quantity::Acceleration)],
        vec![Channel::new("x", Quantity::Displacement)],
        3,
    );
    let err = interconnect(&InterconnectSpec::by_name(vec![
        Subsystem::new("src", s1),
        Subsystem::new("dst", s2),
    ]))
    .unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, SignalError::QuantityMismatch { .. }));
    assert!(msg.contains("src.hub.a") && msg.contains("dst.hub.a"));
    assert!(msg.contains("force (N)") && msg.contains("acceleration (m/s^2)"));
}

#[test]
fn unknown_and_ambiguous_signals_are_named() {
    let (s1, s2, _) = chain();
    let mut spec = InterconnectSpec::by_name(vec![
        Subsystem::new("act", s1.clone()),
        Subsystem::new("str", s2.clone()),
    ]);
    spec.connections = vec![Connection::new("act.f9", "str.f1")];
    let err = interconnect(&spec).unwrap_err();
    assert_eq!(
        err.to_string(),
        "connection 1 (from): no output signal named 'act.f9'"
    );
    // Two subsystems both output "f1": a bare "f1" is ambiguous.
    let mut spec = InterconnectSpec::by_name(vec![
        Subsystem::new("a1", s1.clone()),
        Subsystem::new("a2", s1),
        Subsystem::new("str", s2),
    ]);
    spec.implicit = ImplicitConnections::ExplicitOnly;
    spec.connections = vec![Connection::new("f1", "str.f1")];
    let err = interconnect(&spec).unwrap_err();
    assert!(
        matches!(&err, SignalError::AmbiguousSignal { candidates, .. } if candidates == &["a1.f1".to_string(), "a2.f1".to_string()]),
        "{err}"
    );
}

#[test]
fn explicit_gain_and_fan_out_of_an_external_input() {
    // One external input "f" drives two bodies; body 2's output feeds a gain into a third.
    let b1 = random_sys(
        2,
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x1", Quantity::Displacement)],
        31,
    );
    let b2 = random_sys(
        2,
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x2", Quantity::Displacement)],
        32,
    );
    let b3 = random_sys(
        2,
        vec![Channel::new("xin", Quantity::Displacement)],
        vec![Channel::new("x3", Quantity::Displacement)],
        33,
    );
    let mut spec = InterconnectSpec::by_name(vec![
        Subsystem::new("b1", b1.clone()),
        Subsystem::new("b2", b2.clone()),
        Subsystem::new("b3", b3.clone()),
    ]);
    spec.connections = vec![Connection::with_gain("b2.x2", "b3.xin", 0.5)];
    spec.outputs = Some(vec!["x1".into(), "x2".into(), "x3".into()]);
    let ic = interconnect(&spec).unwrap();
    assert_eq!(ic.plant.n_inputs(), 1);
    assert_eq!(
        ic.input_map[0].1,
        vec!["b1.f".to_string(), "b2.f".to_string()]
    );
    let w = 0.9;
    let got = frf(&ic.plant, w);
    let (g1, g2, g3) = (
        frf(&b1, w)[(0, 0)],
        frf(&b2, w)[(0, 0)],
        frf(&b3, w)[(0, 0)],
    );
    assert!((got[(0, 0)] - g1).norm() < 1e-13 * g1.norm());
    assert!((got[(1, 0)] - g2).norm() < 1e-13 * g2.norm());
    let want = g3 * g2 * 0.5;
    assert!((got[(2, 0)] - want).norm() < 1e-12 * want.norm());
}

#[test]
fn a_subsystem_is_never_implicitly_connected_to_itself() {
    // The structure's force input and displacement output at the strut share a name; an
    // actuator drives the force by name, the displacement stays an output of the plant.
    let st = random_sys(
        2,
        vec![Channel::new("strut.axial", Quantity::Force)],
        vec![Channel::new("strut.axial", Quantity::Displacement)],
        41,
    );
    let act = random_sys(
        1,
        vec![Channel::new("cmd", Quantity::Signal)],
        vec![Channel::new("strut.axial", Quantity::Force)],
        42,
    );
    let mut spec = InterconnectSpec::by_name(vec![
        Subsystem::new("act", act.clone()),
        Subsystem::new("st", st.clone()),
    ]);
    spec.outputs = Some(vec!["st.strut.axial".into()]);
    let ic = interconnect(&spec).unwrap();
    assert_eq!(ic.links.len(), 1);
    assert_eq!(ic.links[0].from, "act.strut.axial");
    let w = 2.3;
    let want = frf(&st, w)[(0, 0)] * frf(&act, w)[(0, 0)];
    assert!((frf(&ic.plant, w)[(0, 0)] - want).norm() < 1e-13 * want.norm());
}
