//! The bounded searches leave a bound they start on when the optimum is inside, stay on a bound
//! where the optimum is, and report a point no coordinate neighbour beats.

use rotorvib_objective::optimize::{
    Bound, Bounds, MultiStartConfig, NelderMeadConfig, multi_start, nelder_mead,
};

fn unit_box(n: usize) -> Bounds {
    Bounds::new(
        (0..n)
            .map(|i| Bound::new(format!("x{i}"), 0.0, 1.0))
            .collect(),
    )
    .unwrap()
}

/// An ill-conditioned, rotated quadratic with its minimum at `c`: condition number 100.
fn quadratic(c: &[f64]) -> impl Fn(&[f64]) -> f64 + '_ {
    move |x: &[f64]| {
        let d: Vec<f64> = x.iter().zip(c).map(|(a, b)| a - b).collect();
        let n = d.len();
        // Rotation mixing neighbours, eigenvalues 1 … 100.
        (0..n)
            .map(|i| {
                let u = (d[i] + d[(i + 1) % n]) / 2f64.sqrt();
                let scale = 1.0 + 99.0 * i as f64 / (n - 1) as f64;
                scale * u * u + 0.5 * d[i] * d[i]
            })
            .sum()
    }
}

#[test]
fn a_start_on_the_bounds_reaches_an_interior_optimum() {
    let c = [0.37, 0.81, 0.12, 0.55];
    let f = quadratic(&c);
    let bounds = unit_box(4);
    for start in [[0.0; 4], [1.0; 4], [0.0, 1.0, 0.0, 1.0]] {
        let r = nelder_mead(&f, &start, &bounds, &NelderMeadConfig::default()).unwrap();
        assert!(r.converged, "start {start:?}");
        for (x, ci) in r.x.iter().zip(&c) {
            assert!((x - ci).abs() < 1e-6, "start {start:?}: x = {:?}", r.x);
        }
        assert!(r.value < 1e-11);
    }
}

#[test]
fn an_optimum_on_one_bound_and_inside_the_others_is_found_from_the_opposite_corner() {
    // Unconstrained minimum at (−0.4, 0.3, 0.6): in [0, 1]³ the optimum is (0, 0.3, 0.6) since
    // the quadratic separates in x₀.
    let f = |x: &[f64]| (x[0] + 0.4).powi(2) + 4.0 * (x[1] - 0.3).powi(2) + (x[2] - 0.6).powi(2);
    let bounds = unit_box(3);
    for start in [[1.0, 0.0, 1.0], [1.0, 1.0, 0.0], [0.5, 0.5, 0.5]] {
        let r = nelder_mead(f, &start, &bounds, &NelderMeadConfig::default()).unwrap();
        assert!(r.x[0].abs() < 1e-7, "start {start:?}: x = {:?}", r.x);
        assert!(
            (r.x[1] - 0.3).abs() < 1e-6 && (r.x[2] - 0.6).abs() < 1e-6,
            "x = {:?}",
            r.x
        );
        assert!((r.value - 0.16).abs() < 1e-10);
    }
}

#[test]
fn no_coordinate_neighbour_beats_the_reported_optimum() {
    let c = [0.05, 0.97, 0.5];
    let f = quadratic(&c);
    let bounds = unit_box(3);
    let cfg = MultiStartConfig {
        starts: 3,
        seed: 11,
        local: NelderMeadConfig::default(),
    };
    let r = multi_start(&f, &[1.0, 0.0, 1.0], &bounds, &cfg).unwrap();
    let x = &r.best.x;
    for i in 0..3 {
        for h in [1e-3, -1e-3, 1e-2, -1e-2] {
            let mut y = x.clone();
            y[i] = (y[i] + h).clamp(0.0, 1.0);
            assert!(
                f(&y) >= r.best.value,
                "x{i} {h:+}: {} < {}",
                f(&y),
                r.best.value
            );
        }
    }
    assert!(r.best.value < 1e-11, "value {}", r.best.value);
}
