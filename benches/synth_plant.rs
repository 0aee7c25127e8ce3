//! Writes one of the benchmark plants of `rotorvib_ss::synth` as Matrix Market files
//! (`A.mtx`, `B.mtx`, `C.mtx`, `D.mtx`, `inputs.txt`, `outputs.txt`) so that `rotorvib frf` and
//! the peers of `benches/peer_frf.py` read the very same numbers.
//!
//! Usage: `cargo run --release --example synth_plant -- KIND N DIR [SEED]`, KIND one of
//! `second-order` (displacement outputs, basis of condition 10), `second-order-acc`
//! (acceleration outputs), `second-order-free` (six rigid-body modes, mixed outputs), `mck`
//! (grounded M/C/K in physical coordinates, displacement outputs), `mck-free` (six free parts,
//! mixed displacement and acceleration outputs); m = 6 inputs, p = 30 outputs.

use rotorvib_io::{Matrix, MmSymmetry, write_matrix_market};
use rotorvib_ss::StateSpace;
use rotorvib_ss::synth::{MckSpec, OutputKind, SecondOrderSpec, mck, second_order};
use std::path::Path;

/// The plant named `kind` with `n` states.
fn plant(kind: &str, n: usize, seed: u64) -> Result<StateSpace, String> {
    let so = |rigid: usize, outputs: OutputKind| {
        second_order(&SecondOrderSpec {
            n_states: n,
            n_inputs: 6,
            n_outputs: 30,
            freq_range_hz: (1.0, 100.0),
            damping_range: (0.005, 0.03),
            rigid_modes: rigid,
            outputs,
            basis_condition: 10.0,
            seed,
        })
    };
    let mk = |rigid: usize, outputs: OutputKind| {
        mck(&MckSpec {
            dofs: n / 2,
            n_inputs: 6,
            n_outputs: 30,
            rigid_modes: rigid,
            outputs,
            seed,
        })
    };
    let sys = match kind {
        "second-order" => so(0, OutputKind::Displacement),
        "second-order-acc" => so(0, OutputKind::Acceleration),
        "second-order-free" => so(6, OutputKind::Mixed),
        "mck" => mk(0, OutputKind::Displacement),
        "mck-free" => mk(6, OutputKind::Mixed),
        other => return Err(format!("unknown plant kind '{other}'")),
    };
    sys.map_err(|e| e.to_string())
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [kind, n, dir, rest @ ..] = &args[..] else {
        return Err("usage: synth_plant KIND N DIR [SEED]".into());
    };
    let n: usize = n.parse().map_err(|_| format!("N '{n}' is not a number"))?;
    let seed: u64 = match rest.first() {
        Some(s) => s
            .parse()
            .map_err(|_| format!("SEED '{s}' is not a number"))?,
        None => 20_261_217,
    };
    let sys = plant(kind, n, seed)?;
    let dir = Path::new(dir);
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (name, m) in [
        ("A", sys.a()),
        ("B", sys.b()),
        ("C", sys.c()),
        ("D", sys.d()),
    ] {
        let path = dir.join(format!("{name}.mtx"));
        write_matrix_market(&path, &Matrix::Real(m.clone()), MmSymmetry::General)
            .map_err(|e| e.to_string())?;
    }
    let names = |chs: &[rotorvib_ss::Channel]| {
        chs.iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    std::fs::write(dir.join("inputs.txt"), names(sys.inputs())).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("outputs.txt"), names(sys.outputs())).map_err(|e| e.to_string())?;
    Ok(())
}
