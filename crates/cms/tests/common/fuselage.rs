//! A fuselage-like 3-D frame: `rings` circular frames of `per_ring` nodes along x, joined by
//! stringers (beams along x), frame segments (beams around each ring) and skin-like diagonal
//! shear beams in every panel, with lumped masses of slowly varying size (equipment) so that the
//! symmetric cylinder's double modes split. Node ids are `1000·(ring + 1) + position + 1`.
//! Shared by the sparse Craig–Bampton tests and the `fuselage_mesh` example.
#![allow(dead_code)]

use rotorvib_cms::{Beam, LumpedMass, Model, Node};

/// Radius of the barrel, m.
pub const RADIUS_M: f64 = 1.0;
/// Frame pitch, m.
pub const PITCH_M: f64 = 0.5;

/// Node id of `pos` on ring `ring`.
pub fn node_id(ring: usize, pos: usize) -> u64 {
    1000 * (ring as u64 + 1) + pos as u64 + 1
}

/// The model. `split` > 0 adds masses that vary around and along the barrel by that fraction.
pub fn fuselage(rings: usize, per_ring: usize, split: f64) -> Model {
    let mut m = Model::default();
    let two_pi = 2.0 * std::f64::consts::PI;
    for r in 0..rings {
        for p in 0..per_ring {
            let a = two_pi * p as f64 / per_ring as f64;
            m.nodes.push(Node::new(
                node_id(r, p),
                [r as f64 * PITCH_M, RADIUS_M * a.cos(), RADIUS_M * a.sin()],
            ));
        }
    }
    // Aluminium sections: stringers, frames, skin diagonals.
    let (e, g, rho) = (70e9, 26e9, 2700.0);
    let sec = |b: f64, h: f64| {
        (
            b * h,
            h * b * b * b / 12.0,
            b * h * h * h / 12.0,
            0.2 * b * h * h * h,
        )
    };
    let (sa, siy, siz, sj) = sec(0.03, 0.02);
    let (fa, fiy, fiz, fj) = sec(0.05, 0.03);
    let (da, diy, diz, dj) = sec(0.02, 0.004);
    let mut id = 1u64;
    let mut beam = |m: &mut Model, a: u64, b: u64, s: (f64, f64, f64, f64), orient: [f64; 3]| {
        m.beams
            .push(Beam::new(id, a, b, e, g, rho, s.0, s.1, s.2, s.3, orient));
        id += 1;
    };
    for r in 0..rings {
        for p in 0..per_ring {
            let q = (p + 1) % per_ring;
            let ang = two_pi * p as f64 / per_ring as f64;
            let radial = [0.0, ang.cos(), ang.sin()];
            // Frame segment around the ring (orientation: the axis).
            beam(
                &mut m,
                node_id(r, p),
                node_id(r, q),
                (fa, fiy, fiz, fj),
                [1.0, 0.0, 0.0],
            );
            if r + 1 < rings {
                // Stringer along x (orientation: radial).
                beam(
                    &mut m,
                    node_id(r, p),
                    node_id(r + 1, p),
                    (sa, siy, siz, sj),
                    radial,
                );
                // Skin diagonal of the panel.
                beam(
                    &mut m,
                    node_id(r, p),
                    node_id(r + 1, q),
                    (da, diy, diz, dj),
                    radial,
                );
            }
        }
    }
    if split > 0.0 {
        let mut mid = 1u64;
        for r in 0..rings {
            for p in 0..per_ring {
                let ang = two_pi * p as f64 / per_ring as f64;
                let f =
                    1.0 + split * (0.5 + 0.5 * (ang + 0.3).sin()) * (1.0 + (r % 7) as f64 / 7.0);
                m.masses.push(LumpedMass {
                    id: mid,
                    node: node_id(r, p),
                    mass_kg: 0.5 * f,
                    inertia_kg_m2: [
                        [1e-4 * f, 0.0, 0.0],
                        [0.0, 1e-4 * f, 0.0],
                        [0.0, 0.0, 1e-4 * f],
                    ],
                    offset_m: [0.0; 3],
                });
                mid += 1;
            }
        }
    }
    m
}
