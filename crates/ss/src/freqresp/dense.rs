//! The dense reference kernel: a complex LU of `jωI − A` per frequency.

use faer::linalg::matmul::matmul;
use faer::prelude::*;
use faer::{Accum, Mat, Par, c64};

/// Dense reference kernel.
#[derive(Debug, Clone)]
pub(super) struct DenseModel {
    pub(super) a: Mat<f64>,
    pub(super) b: Mat<f64>,
    pub(super) c: Mat<f64>,
}

impl DenseModel {
    pub(super) fn eval(&self, s: c64, d: &Mat<f64>) -> Mat<c64> {
        let n = self.a.nrows();
        let sia = Mat::<c64>::from_fn(n, n, |i, j| {
            let v = c64::new(-self.a[(i, j)], 0.0);
            if i == j { v + s } else { v }
        });
        let mut x = Mat::<c64>::from_fn(n, self.b.ncols(), |i, j| c64::new(self.b[(i, j)], 0.0));
        if n > 0 {
            sia.partial_piv_lu().solve_in_place(x.as_mut());
        }
        let cc = Mat::<c64>::from_fn(self.c.nrows(), n, |i, j| c64::new(self.c[(i, j)], 0.0));
        let mut g = Mat::<c64>::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0));
        matmul(
            g.as_mut(),
            Accum::Add,
            cc.as_ref(),
            x.as_ref(),
            c64::new(1.0, 0.0),
            Par::Seq,
        );
        g
    }
}
