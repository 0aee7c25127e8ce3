//! Shared builders for the structural tests.
#![allow(dead_code)]

use rotorvib_cms::{Beam, ComponentSet, Model, Node, Spc};

/// Steel-like rectangular section, b = 0.04 m, h = 0.02 m.
pub const E: f64 = 210e9;
pub const G: f64 = 80e9;
pub const RHO: f64 = 7850.0;
pub const B: f64 = 0.04;
pub const H: f64 = 0.02;

pub fn area() -> f64 {
    B * H
}
/// Bending with deflection along local y (local y = orientation) uses Iz = b_z h_y³/12 with
/// the section's y-extent `H` and z-extent `B`.
pub fn iz() -> f64 {
    B * H * H * H / 12.0
}
pub fn iy() -> f64 {
    H * B * B * B / 12.0
}
pub fn jt() -> f64 {
    0.229 * B * H * H * H
}

/// A straight beam of `n` elements from `start` along unit `dir`, nodes numbered
/// `first_id..`, elements `first_id..`, orientation `orient`.
pub fn beam_line(
    n: usize,
    length: f64,
    start: [f64; 3],
    dir: [f64; 3],
    orient: [f64; 3],
    first_id: u64,
) -> Model {
    let mut m = Model::default();
    for i in 0..=n {
        let s = length * i as f64 / n as f64;
        m.nodes.push(Node::new(
            first_id + i as u64,
            [
                start[0] + s * dir[0],
                start[1] + s * dir[1],
                start[2] + s * dir[2],
            ],
        ));
    }
    for e in 0..n {
        m.beams.push(Beam::new(
            first_id + e as u64,
            first_id + e as u64,
            first_id + e as u64 + 1,
            E,
            G,
            RHO,
            area(),
            iy(),
            iz(),
            jt(),
            orient,
        ));
    }
    m
}

/// Fix every component of every node except those in `free`.
pub fn restrict_to(m: &mut Model, free: &str) {
    let free = ComponentSet::parse(free).unwrap();
    let fixed: String = (1..=6u8)
        .filter(|c| !free.contains(*c))
        .map(|c| char::from(b'0' + c))
        .collect();
    if fixed.is_empty() {
        return;
    }
    let set = ComponentSet::parse(&fixed).unwrap();
    for nd in m.nodes.clone() {
        m.spcs.push(Spc {
            node: nd.id,
            components: set,
        });
    }
}

/// Clamp node `id` (all six components), merging with an existing constraint on it.
pub fn clamp(m: &mut Model, id: u64) {
    m.spcs.retain(|s| s.node != id);
    m.spcs.push(Spc {
        node: id,
        components: ComponentSet::ALL,
    });
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
