//! Writes a fuselage-like 3-D beam mesh (ring frames, stringers, skin diagonals, distributed
//! equipment masses) as the files a finite-element program exports for `rotorvib cb`:
//!
//! * `k.mtx`, `m.mtx`: Matrix Market `coordinate real symmetric` (lower triangle);
//! * `km.op4`: the same matrices as sparse ASCII OP4, named `KAA` and `MAA`;
//! * `dofmap.csv` (`grid,component` per row), `nodes.csv` (`id,x_m,y_m,z_m`);
//! * `boundary.txt`: 8 attachment nodes × 6 DOF = 48 boundary DOFs, four at a quarter and four
//!   at three quarters of the length (gearbox and tail-boom attachments).
//!
//! ```text
//! cargo run --release -p rotorvib-cms --example fuselage_mesh -- RINGS PER_RING OUT_DIR
//! ```
//! DOFs = 6 · RINGS · PER_RING (e.g. 267 × 96 gives 153 792).

#[path = "../tests/common/fuselage.rs"]
mod fuselage;

use rotorvib_io::{
    MmSymmetry, Op4Encoding, Op4Precision, Op4Storage, Op4WriteOptions, SparseMatrix, Triplets,
    write_matrix_market_sparse, write_op4_sparse,
};
use std::fmt::Write as _;
use std::path::PathBuf;

fn full_triplets(a: &faer::sparse::SparseColMat<usize, f64>) -> Triplets<f64> {
    let mut t = Triplets::new(a.nrows(), a.ncols());
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            t.entries.push((i, j, v));
        }
    }
    t
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 3 {
        return Err("usage: fuselage_mesh RINGS PER_RING OUT_DIR".into());
    }
    let rings: usize = args[0].parse()?;
    let per_ring: usize = args[1].parse()?;
    if rings < 4 || per_ring < 8 || !per_ring.is_multiple_of(4) {
        return Err("RINGS must be at least 4 and PER_RING a multiple of 4, at least 8".into());
    }
    let out = PathBuf::from(&args[2]);
    std::fs::create_dir_all(&out)?;
    let model = fuselage::fuselage(rings, per_ring, 0.3);
    let (k, m, dofs) = model.sparse_matrices()?;
    eprintln!(
        "fuselage mesh: {rings} rings x {per_ring} nodes, {} dofs, nnz(K) = {}, nnz(M) = {}",
        k.nrows(),
        k.compute_nnz(),
        m.compute_nnz()
    );
    let (kf, mf) = (
        SparseMatrix::Real(full_triplets(&k)),
        SparseMatrix::Real(full_triplets(&m)),
    );
    drop(k);
    drop(m);
    // Symmetric storage writes the lower triangle.
    write_matrix_market_sparse(out.join("k.mtx"), &kf, MmSymmetry::Symmetric)?;
    write_matrix_market_sparse(out.join("m.mtx"), &mf, MmSymmetry::Symmetric)?;
    write_op4_sparse(
        out.join("km.op4"),
        &[("KAA", &kf), ("MAA", &mf)],
        Op4WriteOptions {
            encoding: Op4Encoding::Ascii,
            storage: Op4Storage::Sparse,
            precision: Op4Precision::Double,
        },
    )?;
    let mut map = String::from("grid,component\n");
    for d in &dofs {
        let _ = writeln!(map, "{},{}", d.grid, d.component);
    }
    std::fs::write(out.join("dofmap.csv"), map)?;
    let mut nodes = String::from("id,x_m,y_m,z_m\n");
    for n in &model.nodes {
        let _ = writeln!(
            nodes,
            "{},{},{},{}",
            n.id, n.xyz_m[0], n.xyz_m[1], n.xyz_m[2]
        );
    }
    std::fs::write(out.join("nodes.csv"), nodes)?;
    let mut b = String::new();
    for ring in [rings / 4, (3 * rings) / 4] {
        for q in 0..4 {
            let _ = writeln!(b, "{} 123456", fuselage::node_id(ring, q * per_ring / 4));
        }
    }
    std::fs::write(out.join("boundary.txt"), b)?;
    Ok(())
}
