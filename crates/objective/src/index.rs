//! The paper's performance index (eq. 6–7): J = yᴴWy + gᴴRg, J₀ = y₀ᴴWy₀, PI = (J/J₀ − 1)·100 %.
//!
//! [`SensorWeights`] is W (over sensors and axes, complex Hermitian positive semidefinite, checked once
//! at construction), [`ParameterWeights`] is R (over tuning parameters, real symmetric positive
//! semidefinite), and [`PerformanceIndex`] combines them with the nominal responses of one or more load
//! cases, so that J₀ is computed once and every later evaluation is allocation-free.

use faer::{Mat, Side, c64};

use crate::error::ObjectiveError;
use crate::iso2631::FrequencyWeighting;

/// Relative tolerance of the Hermitian-symmetry check, times the largest |entry|.
const HERMITIAN_RTOL: f64 = 1e-10;

fn label_of(labels: &[String], i: usize) -> String {
    labels
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("entry {i}"))
}

fn check_labels(
    labels: Option<&[&str]>,
    n: usize,
    what: &str,
) -> Result<Vec<String>, ObjectiveError> {
    match labels {
        None => Ok((0..n).map(|i| format!("entry {i}")).collect()),
        Some(l) if l.len() == n => Ok(l.iter().map(|s| s.to_string()).collect()),
        Some(l) => Err(ObjectiveError::LengthMismatch {
            what: format!("{what} labels"),
            expected: n,
            found: l.len(),
        }),
    }
}

#[derive(Debug, Clone)]
enum SensorKind {
    Diagonal(Vec<f64>),
    Full(Mat<c64>),
}

/// W: the weighting of sensors and axes in J = yᴴWy + gᴴRg.
///
/// Either diagonal (one non-negative weight per sensor, the usual case, evaluated in O(n)) or a full
/// n × n complex Hermitian positive semidefinite matrix (evaluated in O(n²) from its upper triangle).
/// Units: W_ii is in 1/(unit of y_i)² so that yᴴWy is dimensionless; [`SensorWeights::diagonal_normalised`]
/// builds W_ii = w_i / y_ref,i² from a reference amplitude in the sensor's own unit.
///
/// Checked once at construction: finite entries, a real non-negative diagonal, Hermitian symmetry
/// (|W_ij − conj(W_ji)| ≤ 1e-10·max|W|) and no eigenvalue below −64·n·ε·λ_max.
///
/// # Example
/// ```
/// use rotorvib_objective::SensorWeights;
/// use faer::c64;
/// let w = SensorWeights::diagonal(&[1.0, 0.5]).unwrap();
/// let y = [c64::new(3.0, 4.0), c64::new(0.0, 2.0)];
/// // 1·25 + 0.5·4
/// assert_eq!(w.quadratic_form(&y).unwrap(), 27.0);
/// ```
#[derive(Debug, Clone)]
pub struct SensorWeights {
    kind: SensorKind,
    labels: Vec<String>,
}

impl SensorWeights {
    /// Diagonal W = diag(weights). Weights are finite and ≥ 0.
    ///
    /// # Errors
    /// [`ObjectiveError::Empty`], [`ObjectiveError::NonFinite`], [`ObjectiveError::NegativeDiagonal`]
    /// naming the entry.
    pub fn diagonal(weights: &[f64]) -> Result<Self, ObjectiveError> {
        Self::diagonal_impl(weights, None)
    }

    /// Diagonal W with one label (channel name, e.g. `ckpt1.az`) per sensor, used in error messages.
    ///
    /// # Errors
    /// As [`SensorWeights::diagonal`], plus [`ObjectiveError::LengthMismatch`] if the label count differs.
    pub fn diagonal_labelled(weights: &[f64], labels: &[&str]) -> Result<Self, ObjectiveError> {
        Self::diagonal_impl(weights, Some(labels))
    }

    /// Diagonal W_ii = w_i / y_ref,i²: a dimensionless priority w_i and a reference amplitude y_ref,i
    /// (> 0, in the sensor's unit, e.g. 0.1 m/s² for an acceleration) so that yᴴWy is dimensionless.
    ///
    /// # Errors
    /// As [`SensorWeights::diagonal`]; [`ObjectiveError::InvalidValue`] for a reference that is not
    /// finite and positive; [`ObjectiveError::LengthMismatch`] if the lengths differ.
    pub fn diagonal_normalised(
        weights: &[f64],
        reference: &[f64],
        labels: Option<&[&str]>,
    ) -> Result<Self, ObjectiveError> {
        if reference.len() != weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "sensor reference amplitudes".into(),
                expected: weights.len(),
                found: reference.len(),
            });
        }
        let mut w = Vec::with_capacity(weights.len());
        for (i, (&wi, &ri)) in weights.iter().zip(reference).enumerate() {
            if !(ri.is_finite() && ri > 0.0) {
                return Err(ObjectiveError::InvalidValue {
                    name: format!("reference amplitude of sensor {i}"),
                    value: ri,
                    reason: "must be finite and positive",
                });
            }
            w.push(wi / (ri * ri));
        }
        Self::diagonal_impl(&w, labels)
    }

    fn diagonal_impl(weights: &[f64], labels: Option<&[&str]>) -> Result<Self, ObjectiveError> {
        if weights.is_empty() {
            return Err(ObjectiveError::Empty { matrix: "W" });
        }
        let labels = check_labels(labels, weights.len(), "sensor")?;
        for (i, &w) in weights.iter().enumerate() {
            if !w.is_finite() {
                return Err(ObjectiveError::NonFinite {
                    matrix: "W",
                    row: i,
                    col: i,
                    label: label_of(&labels, i),
                    value: w.to_string(),
                });
            }
            if w < 0.0 {
                return Err(ObjectiveError::NegativeDiagonal {
                    matrix: "W",
                    index: i,
                    label: label_of(&labels, i),
                    value: w,
                });
            }
        }
        Ok(Self {
            kind: SensorKind::Diagonal(weights.to_vec()),
            labels,
        })
    }

    /// Full complex W (n × n), checked Hermitian positive semidefinite.
    ///
    /// # Errors
    /// [`ObjectiveError::NotSquare`], [`ObjectiveError::Empty`], [`ObjectiveError::NonFinite`],
    /// [`ObjectiveError::ComplexDiagonal`], [`ObjectiveError::NegativeDiagonal`],
    /// [`ObjectiveError::NotHermitian`] (naming the entry), [`ObjectiveError::NegativeEigenvalue`]
    /// (naming the eigenvalue and the entry that dominates its eigenvector).
    pub fn full(w: Mat<c64>) -> Result<Self, ObjectiveError> {
        Self::full_impl(w, None)
    }

    /// Full W with one label per sensor, used in error messages.
    ///
    /// # Errors
    /// As [`SensorWeights::full`], plus [`ObjectiveError::LengthMismatch`] for the labels.
    pub fn full_labelled(w: Mat<c64>, labels: &[&str]) -> Result<Self, ObjectiveError> {
        Self::full_impl(w, Some(labels))
    }

    fn full_impl(w: Mat<c64>, labels: Option<&[&str]>) -> Result<Self, ObjectiveError> {
        let (rows, cols) = (w.nrows(), w.ncols());
        if rows != cols {
            return Err(ObjectiveError::NotSquare {
                matrix: "W",
                rows,
                cols,
            });
        }
        if rows == 0 {
            return Err(ObjectiveError::Empty { matrix: "W" });
        }
        let labels = check_labels(labels, rows, "sensor")?;
        let mut scale = 0.0f64;
        for j in 0..cols {
            for i in 0..rows {
                let v = w[(i, j)];
                if !(v.re.is_finite() && v.im.is_finite()) {
                    return Err(ObjectiveError::NonFinite {
                        matrix: "W",
                        row: i,
                        col: j,
                        label: label_of(&labels, i),
                        value: format!("{v}"),
                    });
                }
                scale = scale.max(v.norm());
            }
        }
        let tol = HERMITIAN_RTOL * scale;
        for i in 0..rows {
            let d = w[(i, i)];
            if d.im.abs() > tol {
                return Err(ObjectiveError::ComplexDiagonal {
                    matrix: "W",
                    index: i,
                    label: label_of(&labels, i),
                    imag: d.im,
                });
            }
            if d.re < 0.0 {
                return Err(ObjectiveError::NegativeDiagonal {
                    matrix: "W",
                    index: i,
                    label: label_of(&labels, i),
                    value: d.re,
                });
            }
            for j in (i + 1)..cols {
                let a = w[(i, j)];
                let b = w[(j, i)].conj();
                if (a - b).norm() > tol {
                    return Err(ObjectiveError::NotHermitian {
                        matrix: "W",
                        row: i,
                        col: j,
                        row_label: label_of(&labels, i),
                        col_label: label_of(&labels, j),
                        value: a,
                        mirror: b,
                    });
                }
            }
        }
        let eig = w
            .self_adjoint_eigen(Side::Upper)
            .map_err(|_| ObjectiveError::EigenFailed { matrix: "W" })?;
        let s = eig.S();
        let u = eig.U();
        let n = rows;
        let values: Vec<f64> = (0..n).map(|k| s[k].re).collect();
        check_psd(
            "W",
            &values,
            |k| (0..n).map(|i| u[(i, k)].norm()).collect(),
            &labels,
        )?;
        Ok(Self {
            kind: SensorKind::Full(w),
            labels,
        })
    }

    /// Number of sensors n (the length of y).
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Always false: an empty W is rejected at construction.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The sensor labels (the index as text where none were given).
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The diagonal weights, if W is diagonal.
    pub fn as_diagonal(&self) -> Option<&[f64]> {
        match &self.kind {
            SensorKind::Diagonal(d) => Some(d),
            SensorKind::Full(_) => None,
        }
    }

    /// yᴴWy for a complex response vector y of length n, allocation-free.
    ///
    /// Diagonal W: Σ W_ii |y_i|², O(n). Full W: Σ W_ii |y_i|² + 2 Re Σ_{i<j} conj(y_i) W_ij y_j, O(n²),
    /// which is real for the Hermitian W checked at construction.
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] if y does not have n entries.
    pub fn quadratic_form(&self, y: &[c64]) -> Result<f64, ObjectiveError> {
        if y.len() != self.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "response vector y".into(),
                expected: self.len(),
                found: y.len(),
            });
        }
        Ok(self.quadratic_form_unchecked(y))
    }

    #[inline]
    fn quadratic_form_unchecked(&self, y: &[c64]) -> f64 {
        match &self.kind {
            SensorKind::Diagonal(d) => diagonal_form(d, y),
            SensorKind::Full(w) => {
                let n = y.len();
                let mut diag = 0.0;
                let mut off = 0.0;
                for i in 0..n {
                    diag += w[(i, i)].re * y[i].norm_sqr();
                    let yi = y[i].conj();
                    let mut acc = c64::new(0.0, 0.0);
                    for j in (i + 1)..n {
                        acc += w[(i, j)] * y[j];
                    }
                    off += (yi * acc).re;
                }
                diag + 2.0 * off
            }
        }
    }

    /// The frequency-weighted W' = Hᴴ W H with H = diag(h): the objective of the weighted responses
    /// y_w,i = h_i y_i, so that y_wᴴ W y_w = yᴴ W' y. For a diagonal W, W'_ii = W_ii |h_i|².
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] if h does not have n entries; [`ObjectiveError::NonFinite`]
    /// for a non-finite gain.
    pub fn frequency_weighted(&self, h: &[c64]) -> Result<SensorWeights, ObjectiveError> {
        if h.len() != self.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "per-sensor gains h".into(),
                expected: self.len(),
                found: h.len(),
            });
        }
        for (i, v) in h.iter().enumerate() {
            if !(v.re.is_finite() && v.im.is_finite()) {
                return Err(ObjectiveError::NonFinite {
                    matrix: "h",
                    row: i,
                    col: 0,
                    label: label_of(&self.labels, i),
                    value: format!("{v}"),
                });
            }
        }
        let kind = match &self.kind {
            SensorKind::Diagonal(d) => {
                SensorKind::Diagonal(d.iter().zip(h).map(|(w, g)| w * g.norm_sqr()).collect())
            }
            SensorKind::Full(w) => SensorKind::Full(Mat::from_fn(w.nrows(), w.ncols(), |i, j| {
                h[i].conj() * w[(i, j)] * h[j]
            })),
        };
        Ok(SensorWeights {
            kind,
            labels: self.labels.clone(),
        })
    }

    /// W weighted per sensor by ISO 2631-1 frequency weightings at ω: W' = Hᴴ W H with
    /// h_i = H_i(jω) where `filters[i]` is `Some`, and h_i = 1 (unweighted, e.g. body-part outputs)
    /// where it is `None`. The k factors of the standard belong in W itself (W_ii = k_i²).
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] if `filters` does not have n entries;
    /// [`ObjectiveError::InvalidValue`] for a negative or non-finite ω.
    pub fn iso_weighted(
        &self,
        filters: &[Option<FrequencyWeighting>],
        omega_rad_s: f64,
    ) -> Result<SensorWeights, ObjectiveError> {
        if !(omega_rad_s.is_finite() && omega_rad_s >= 0.0) {
            return Err(ObjectiveError::InvalidValue {
                name: "omega_rad_s".into(),
                value: omega_rad_s,
                reason: "must be finite and non-negative",
            });
        }
        if filters.len() != self.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "per-sensor frequency weightings".into(),
                expected: self.len(),
                found: filters.len(),
            });
        }
        let h: Vec<c64> = filters
            .iter()
            .map(|f| match f {
                Some(f) => f.response(omega_rad_s),
                None => c64::new(1.0, 0.0),
            })
            .collect();
        self.frequency_weighted(&h)
    }
}

/// Σ d_i |y_i|² with four independent partial sums, so the loop pipelines and vectorises; the
/// summation order is fixed, so equal inputs give bit-identical results.
#[inline]
fn diagonal_form(d: &[f64], y: &[c64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let dc = d.chunks_exact(4);
    let yc = y.chunks_exact(4);
    let (dr, yr) = (dc.remainder(), yc.remainder());
    for (dk, yk) in dc.zip(yc) {
        for l in 0..4 {
            acc[l] += dk[l] * (yk[l].re * yk[l].re + yk[l].im * yk[l].im);
        }
    }
    let mut tail = 0.0;
    for (w, v) in dr.iter().zip(yr) {
        tail += w * (v.re * v.re + v.im * v.im);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Checks that no eigenvalue is below −64·n·ε·max|λ|; names the dominant entry of the offending vector.
fn check_psd(
    matrix: &'static str,
    values: &[f64],
    vector_abs: impl Fn(usize) -> Vec<f64>,
    labels: &[String],
) -> Result<(), ObjectiveError> {
    let n = values.len();
    let largest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 64.0 * n as f64 * f64::EPSILON * largest;
    let (kmin, &lmin) = values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .expect("non-empty matrix");
    if lmin < -tol {
        let v = vector_abs(kmin);
        let (dominant_index, _) = v
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("non-empty vector");
        return Err(ObjectiveError::NegativeEigenvalue {
            matrix,
            eigenvalue: lmin,
            largest: values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            dominant_index,
            dominant_label: label_of(labels, dominant_index),
        });
    }
    Ok(())
}

/// The cost of one tuning parameter in a diagonal R: R_ii = weight / reference².
///
/// `reference` is a value of the parameter in its SI unit (kg, N/m, …) at which the cost term
/// weight·(g_i/reference)² equals `weight`; this makes gᴴRg dimensionless.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterCost {
    /// Name of the parameter (e.g. `msa1.mass_kg`), used in error messages.
    pub name: String,
    /// Dimensionless weight (≥ 0).
    pub weight: f64,
    /// Reference value in the parameter's SI unit (> 0).
    pub reference: f64,
}

#[derive(Debug, Clone)]
enum ParamKind {
    Diagonal(Vec<f64>),
    Full(Mat<f64>),
}

/// R: the weighting of the tuning parameters g in J = yᴴWy + gᴴRg (g real).
///
/// Diagonal from [`ParameterCost`]s (R_ii = weight/reference², so J is dimensionless), or a full real
/// symmetric positive semidefinite matrix whose entries are in 1/(unit_i·unit_j). [`ParameterWeights::zero`]
/// is R = 0 (no cost on the parameters).
///
/// # Example
/// ```
/// use rotorvib_objective::{ParameterCost, ParameterWeights};
/// // 5 kg costs 0.1 (10 % of a nominal J of 1) at the reference 5 kg.
/// let r = ParameterWeights::diagonal(&[ParameterCost { name: "mass_kg".into(), weight: 0.1, reference: 5.0 }]).unwrap();
/// assert!((r.quadratic_form(&[5.0]).unwrap() - 0.1).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct ParameterWeights {
    kind: ParamKind,
    labels: Vec<String>,
}

impl ParameterWeights {
    /// R = 0 for `n` parameters.
    pub fn zero(n: usize) -> Self {
        Self {
            kind: ParamKind::Diagonal(vec![0.0; n]),
            labels: (0..n).map(|i| format!("parameter {i}")).collect(),
        }
    }

    /// Diagonal R from per-parameter costs.
    ///
    /// # Errors
    /// [`ObjectiveError::NegativeDiagonal`] for a negative weight, [`ObjectiveError::NonFinite`] for a
    /// non-finite weight, [`ObjectiveError::InvalidValue`] for a reference that is not finite and positive.
    pub fn diagonal(costs: &[ParameterCost]) -> Result<Self, ObjectiveError> {
        let labels: Vec<String> = costs.iter().map(|c| c.name.clone()).collect();
        let mut d = Vec::with_capacity(costs.len());
        for (i, c) in costs.iter().enumerate() {
            if !c.weight.is_finite() {
                return Err(ObjectiveError::NonFinite {
                    matrix: "R",
                    row: i,
                    col: i,
                    label: c.name.clone(),
                    value: c.weight.to_string(),
                });
            }
            if c.weight < 0.0 {
                return Err(ObjectiveError::NegativeDiagonal {
                    matrix: "R",
                    index: i,
                    label: c.name.clone(),
                    value: c.weight,
                });
            }
            if !(c.reference.is_finite() && c.reference > 0.0) {
                return Err(ObjectiveError::InvalidValue {
                    name: format!("reference of parameter {}", c.name),
                    value: c.reference,
                    reason: "must be finite and positive",
                });
            }
            d.push(c.weight / (c.reference * c.reference));
        }
        Ok(Self {
            kind: ParamKind::Diagonal(d),
            labels,
        })
    }

    /// Full real R (n × n), checked symmetric positive semidefinite; `names` label the parameters.
    ///
    /// # Errors
    /// [`ObjectiveError::NotSquare`], [`ObjectiveError::LengthMismatch`] (names), [`ObjectiveError::NonFinite`],
    /// [`ObjectiveError::NegativeDiagonal`], [`ObjectiveError::NotHermitian`] (asymmetric entry),
    /// [`ObjectiveError::NegativeEigenvalue`].
    pub fn full(r: Mat<f64>, names: &[&str]) -> Result<Self, ObjectiveError> {
        let (rows, cols) = (r.nrows(), r.ncols());
        if rows != cols {
            return Err(ObjectiveError::NotSquare {
                matrix: "R",
                rows,
                cols,
            });
        }
        let labels = check_labels(Some(names), rows, "parameter")?;
        let mut scale = 0.0f64;
        for j in 0..cols {
            for i in 0..rows {
                let v = r[(i, j)];
                if !v.is_finite() {
                    return Err(ObjectiveError::NonFinite {
                        matrix: "R",
                        row: i,
                        col: j,
                        label: label_of(&labels, i),
                        value: v.to_string(),
                    });
                }
                scale = scale.max(v.abs());
            }
        }
        let tol = HERMITIAN_RTOL * scale;
        for i in 0..rows {
            if r[(i, i)] < 0.0 {
                return Err(ObjectiveError::NegativeDiagonal {
                    matrix: "R",
                    index: i,
                    label: label_of(&labels, i),
                    value: r[(i, i)],
                });
            }
            for j in (i + 1)..cols {
                if (r[(i, j)] - r[(j, i)]).abs() > tol {
                    return Err(ObjectiveError::NotHermitian {
                        matrix: "R",
                        row: i,
                        col: j,
                        row_label: label_of(&labels, i),
                        col_label: label_of(&labels, j),
                        value: c64::new(r[(i, j)], 0.0),
                        mirror: c64::new(r[(j, i)], 0.0),
                    });
                }
            }
        }
        if rows > 0 {
            let eig = r
                .self_adjoint_eigen(Side::Upper)
                .map_err(|_| ObjectiveError::EigenFailed { matrix: "R" })?;
            let s = eig.S();
            let u = eig.U();
            let values: Vec<f64> = (0..rows).map(|k| s[k]).collect();
            check_psd(
                "R",
                &values,
                |k| (0..rows).map(|i| u[(i, k)].abs()).collect(),
                &labels,
            )?;
        }
        Ok(Self {
            kind: ParamKind::Full(r),
            labels,
        })
    }

    /// Number of tuning parameters.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True when there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The parameter names.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// gᵀRg, allocation-free (O(n) diagonal, O(n²) full).
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] if g does not have n entries.
    pub fn quadratic_form(&self, g: &[f64]) -> Result<f64, ObjectiveError> {
        if g.len() != self.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "parameter vector g".into(),
                expected: self.len(),
                found: g.len(),
            });
        }
        Ok(match &self.kind {
            ParamKind::Diagonal(d) => d.iter().zip(g).map(|(r, x)| r * x * x).sum(),
            ParamKind::Full(r) => {
                let n = g.len();
                let mut acc = 0.0;
                for i in 0..n {
                    acc += r[(i, i)] * g[i] * g[i];
                    for j in (i + 1)..n {
                        acc += 2.0 * r[(i, j)] * g[i] * g[j];
                    }
                }
                acc
            }
        })
    }
}

/// One evaluation of the performance index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexValue {
    /// J = Σ_c w_c y_cᴴWy_c + gᴴRg (dimensionless).
    pub j: f64,
    /// J₀ = Σ_c w_c y_0cᴴWy_0c of the nominal plant.
    pub j0: f64,
    /// The sensor part Σ_c w_c y_cᴴWy_c.
    pub sensor_part: f64,
    /// The parameter part gᴴRg.
    pub parameter_part: f64,
    /// PI = (J/J₀ − 1)·100 %, computed as (J − J₀)/J₀·100 so that J = J₀ gives exactly 0.
    pub pi_percent: f64,
}

/// PI = (J/J₀ − 1)·100 %, evaluated as (J − J₀)/J₀·100 (exactly 0 when J = J₀).
///
/// # Example
/// ```
/// assert_eq!(rotorvib_objective::pi_percent(0.25, 1.0), -75.0);
/// ```
pub fn pi_percent(j: f64, j0: f64) -> f64 {
    (j - j0) / j0 * 100.0
}

/// J, J₀, PI and the two terms of J for one design and one set of load cases: the one place a
/// performance index is formed from phasors.
///
/// J = Σ_c w_c y_cᴴ W y_c + gᴴ R g, J₀ = Σ_c w_c y_0cᴴ W y_0c, PI = (J/J₀ − 1)·100 %, with the
/// nominal responses `nominal` and the responses with the devices `responses` each concatenated
/// case after case (n = `w.len()` entries per case), `g` the design's parameters in the SI units
/// R was built for. Equivalent to [`PerformanceIndex::new_flat`] followed by
/// [`PerformanceIndex::evaluate_flat`]; a loop that evaluates many designs against the same
/// nominal responses keeps the [`PerformanceIndex`] instead.
///
/// # Errors
/// As [`PerformanceIndex::new`] and [`PerformanceIndex::evaluate_flat`]; a `g` whose length is
/// not R's is [`ObjectiveError::LengthMismatch`].
///
/// # Example
/// ```
/// use faer::c64;
/// use rotorvib_objective::{ParameterCost, ParameterWeights, SensorWeights, performance_index};
/// let w = SensorWeights::diagonal(&[1.0]).unwrap();
/// let r = ParameterWeights::diagonal(&[ParameterCost { name: "m".into(), weight: 0.5, reference: 10.0 }]).unwrap();
/// let v = performance_index(&w, &r, &[1.0], &[c64::new(2.0, 0.0)], &[c64::new(1.0, 0.0)], &[10.0]).unwrap();
/// // J = 1 + 0.5, J0 = 4.
/// assert_eq!((v.sensor_part, v.parameter_part, v.j, v.j0), (1.0, 0.5, 1.5, 4.0));
/// assert_eq!(v.pi_percent, -62.5);
/// ```
pub fn performance_index(
    w: &SensorWeights,
    r: &ParameterWeights,
    case_weights: &[f64],
    nominal: &[c64],
    responses: &[c64],
    g: &[f64],
) -> Result<IndexValue, ObjectiveError> {
    PerformanceIndex::new_flat(w.clone(), r.clone(), case_weights, nominal)?
        .evaluate_flat(responses, g)
}

/// The performance index of the paper (eq. 6–7) over one or several load cases.
///
/// J = Σ_c w_c y_cᴴ W y_c + gᴴ R g, J₀ = Σ_c w_c y_0cᴴ W y_0c (nominal plant, no parameter cost),
/// PI = (J/J₀ − 1)·100 %. The parameter cost is counted once, not once per load case: this equals
/// Σ_c w_c J_c with J_c = y_cᴴWy_c + gᴴRg exactly when Σ_c w_c = 1.
///
/// Responses are complex peak phasors of the performance sensors, one vector of n entries per load
/// case; [`PerformanceIndex::evaluate_flat`] takes them concatenated case after case (the layout a
/// tuning loop fills in place). Evaluations allocate nothing.
///
/// # Example
/// ```
/// use rotorvib_objective::{ParameterWeights, PerformanceIndex, SensorWeights};
/// use faer::c64;
/// let w = SensorWeights::diagonal(&[1.0]).unwrap();
/// let y0 = [c64::new(2.0, 0.0)];
/// let index = PerformanceIndex::new(w, ParameterWeights::zero(0), &[1.0], &[&y0]).unwrap();
/// let v = index.evaluate(&[&[c64::new(1.0, 0.0)]], &[]).unwrap();
/// assert_eq!(v.pi_percent, -75.0); // J = 1, J0 = 4
/// ```
#[derive(Debug, Clone)]
pub struct PerformanceIndex {
    w: SensorWeights,
    r: ParameterWeights,
    case_weights: Vec<f64>,
    j0: f64,
    j0_cases: Vec<f64>,
}

impl PerformanceIndex {
    /// Builds the index and computes J₀ from the nominal responses (one slice of n entries per case).
    ///
    /// # Errors
    /// [`ObjectiveError::InvalidCaseWeight`], [`ObjectiveError::NoLoadCase`],
    /// [`ObjectiveError::LengthMismatch`] (case count or vector length), [`ObjectiveError::NonFinite`]
    /// for a non-finite nominal response, [`ObjectiveError::ZeroReference`] if J₀ is not positive.
    pub fn new(
        w: SensorWeights,
        r: ParameterWeights,
        case_weights: &[f64],
        nominal: &[&[c64]],
    ) -> Result<Self, ObjectiveError> {
        if nominal.len() != case_weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "nominal responses (one per load case)".into(),
                expected: case_weights.len(),
                found: nominal.len(),
            });
        }
        let mut positive = false;
        for (c, &wc) in case_weights.iter().enumerate() {
            if !(wc.is_finite() && wc >= 0.0) {
                return Err(ObjectiveError::InvalidCaseWeight { case: c, value: wc });
            }
            positive |= wc > 0.0;
        }
        if !positive {
            return Err(ObjectiveError::NoLoadCase);
        }
        let mut j0_cases = Vec::with_capacity(nominal.len());
        for (c, y0) in nominal.iter().enumerate() {
            for (i, v) in y0.iter().enumerate() {
                if !(v.re.is_finite() && v.im.is_finite()) {
                    return Err(ObjectiveError::NonFinite {
                        matrix: "y0",
                        row: i,
                        col: c,
                        label: label_of(&w.labels, i),
                        value: format!("{v}"),
                    });
                }
            }
            j0_cases.push(w.quadratic_form(y0)?);
        }
        let j0: f64 = case_weights.iter().zip(&j0_cases).map(|(a, b)| a * b).sum();
        if !(j0.is_finite() && j0 > 0.0) {
            return Err(ObjectiveError::ZeroReference { j0 });
        }
        Ok(Self {
            w,
            r,
            case_weights: case_weights.to_vec(),
            j0,
            j0_cases,
        })
    }

    /// As [`PerformanceIndex::new`], with the nominal responses concatenated case after case.
    ///
    /// # Errors
    /// As [`PerformanceIndex::new`]; [`ObjectiveError::LengthMismatch`] if the length is not
    /// (number of cases)·n.
    pub fn new_flat(
        w: SensorWeights,
        r: ParameterWeights,
        case_weights: &[f64],
        nominal: &[c64],
    ) -> Result<Self, ObjectiveError> {
        let n = w.len();
        if nominal.len() != n * case_weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "concatenated nominal responses".into(),
                expected: n * case_weights.len(),
                found: nominal.len(),
            });
        }
        let cases: Vec<&[c64]> = nominal.chunks(n).collect();
        Self::new(w, r, case_weights, &cases)
    }

    /// J₀, the weighted nominal objective.
    pub fn j0(&self) -> f64 {
        self.j0
    }

    /// y_0cᴴWy_0c per load case (unweighted by w_c).
    pub fn j0_per_case(&self) -> &[f64] {
        &self.j0_cases
    }

    /// The sensor weighting W.
    pub fn sensor_weights(&self) -> &SensorWeights {
        &self.w
    }

    /// The parameter weighting R.
    pub fn parameter_weights(&self) -> &ParameterWeights {
        &self.r
    }

    /// The load-case weights w_c.
    pub fn case_weights(&self) -> &[f64] {
        &self.case_weights
    }

    /// J, J₀ and PI for the responses of every load case and the parameters g. Allocation-free.
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] for a wrong case count or vector length.
    pub fn evaluate(&self, responses: &[&[c64]], g: &[f64]) -> Result<IndexValue, ObjectiveError> {
        if responses.len() != self.case_weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "responses (one per load case)".into(),
                expected: self.case_weights.len(),
                found: responses.len(),
            });
        }
        let mut sensor_part = 0.0;
        for (wc, y) in self.case_weights.iter().zip(responses) {
            sensor_part += wc * self.w.quadratic_form(y)?;
        }
        self.finish(sensor_part, g)
    }

    /// As [`PerformanceIndex::evaluate`], with the responses concatenated case after case
    /// (length (number of cases)·n). Allocation-free.
    ///
    /// # Errors
    /// [`ObjectiveError::LengthMismatch`] for a wrong length.
    pub fn evaluate_flat(
        &self,
        responses: &[c64],
        g: &[f64],
    ) -> Result<IndexValue, ObjectiveError> {
        let n = self.w.len();
        if responses.len() != n * self.case_weights.len() {
            return Err(ObjectiveError::LengthMismatch {
                what: "concatenated responses".into(),
                expected: n * self.case_weights.len(),
                found: responses.len(),
            });
        }
        let mut sensor_part = 0.0;
        for (wc, y) in self.case_weights.iter().zip(responses.chunks_exact(n)) {
            sensor_part += wc * self.w.quadratic_form_unchecked(y);
        }
        self.finish(sensor_part, g)
    }

    fn finish(&self, sensor_part: f64, g: &[f64]) -> Result<IndexValue, ObjectiveError> {
        let parameter_part = self.r.quadratic_form(g)?;
        let j = sensor_part + parameter_part;
        Ok(IndexValue {
            j,
            j0: self.j0,
            sensor_part,
            parameter_part,
            pi_percent: pi_percent(j, self.j0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> c64 {
        c64::new(re, im)
    }

    #[test]
    fn diagonal_matches_full_of_same_diagonal() {
        let d = [0.3, 2.0, 0.0, 1.5];
        let y = [c(1.0, -2.0), c(0.5, 0.25), c(7.0, 7.0), c(-3.0, 0.1)];
        let wd = SensorWeights::diagonal(&d).unwrap();
        let wf = SensorWeights::full(Mat::from_fn(4, 4, |i, j| {
            if i == j { c(d[i], 0.0) } else { c(0.0, 0.0) }
        }))
        .unwrap();
        let a = wd.quadratic_form(&y).unwrap();
        let b = wf.quadratic_form(&y).unwrap();
        let expected = 0.3 * 5.0 + 2.0 * 0.3125 + 1.5 * 9.01;
        assert!((a - expected).abs() < 1e-14 * expected);
        assert!((b - expected).abs() < 1e-14 * expected);
    }

    #[test]
    fn full_hermitian_form_equals_gram_form() {
        // W = LᴴL is Hermitian PSD; yᴴWy = |Ly|².
        let l = Mat::from_fn(3, 3, |i, j| {
            c((i + 2 * j) as f64 * 0.3 - 0.4, (i as f64 - j as f64) * 0.2)
        });
        let w = Mat::from_fn(3, 3, |i, j| {
            (0..3).map(|k| l[(k, i)].conj() * l[(k, j)]).sum::<c64>()
        });
        let y = [c(1.0, 0.5), c(-0.2, 2.0), c(0.7, -1.1)];
        let ly: Vec<c64> = (0..3)
            .map(|k| (0..3).map(|j| l[(k, j)] * y[j]).sum())
            .collect();
        let expected: f64 = ly.iter().map(|v| v.norm_sqr()).sum();
        let got = SensorWeights::full(w).unwrap().quadratic_form(&y).unwrap();
        assert!(
            (got - expected).abs() < 1e-13 * expected,
            "{got} vs {expected}"
        );
    }

    #[test]
    fn rejects_negative_diagonal_with_label() {
        let e =
            SensorWeights::diagonal_labelled(&[1.0, -0.5], &["ckpt1.az", "ckpt2.az"]).unwrap_err();
        assert!(matches!(
            e,
            ObjectiveError::NegativeDiagonal { index: 1, .. }
        ));
        assert!(e.to_string().contains("ckpt2.az"), "{e}");
    }

    #[test]
    fn rejects_non_hermitian_and_indefinite() {
        let mut w = Mat::from_fn(2, 2, |i, j| if i == j { c(1.0, 0.0) } else { c(0.5, 0.1) });
        // W[1,0] should be conj(W[0,1]) = 0.5 - 0.1j
        let e = SensorWeights::full(w.clone()).unwrap_err();
        assert!(
            matches!(e, ObjectiveError::NotHermitian { row: 0, col: 1, .. }),
            "{e}"
        );
        w[(1, 0)] = c(0.5, -0.1);
        SensorWeights::full(w.clone()).unwrap();
        // [[1, 2],[2, 1]] has eigenvalues 3 and −1.
        let w = Mat::from_fn(2, 2, |i, j| if i == j { c(1.0, 0.0) } else { c(2.0, 0.0) });
        match SensorWeights::full_labelled(w, &["a", "b"]).unwrap_err() {
            ObjectiveError::NegativeEigenvalue {
                eigenvalue,
                largest,
                ..
            } => {
                assert!((eigenvalue + 1.0).abs() < 1e-12);
                assert!((largest - 3.0).abs() < 1e-12);
            }
            e => panic!("unexpected {e}"),
        }
        // Rank-one PSD (eigenvalues 2, 0) is accepted.
        let w = Mat::from_fn(2, 2, |_, _| c(1.0, 0.0));
        SensorWeights::full(w).unwrap();
    }

    #[test]
    fn full_r_checked() {
        let ok = Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 1.0 });
        let r = ParameterWeights::full(ok, &["m", "k"]).unwrap();
        // gᵀRg = 2·1 + 2·1·1·(−2)... with g = [1, −2]: 2 + 8 − 4 = 6
        assert!((r.quadratic_form(&[1.0, -2.0]).unwrap() - 6.0).abs() < 1e-14);
        let bad = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 3.0 });
        let e = ParameterWeights::full(bad, &["m", "k"]).unwrap_err();
        assert!(
            matches!(e, ObjectiveError::NegativeEigenvalue { .. }),
            "{e}"
        );
        let asym = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { (i + 1) as f64 * 0.1 });
        assert!(matches!(
            ParameterWeights::full(asym, &["m", "k"]).unwrap_err(),
            ObjectiveError::NotHermitian { .. }
        ));
    }

    #[test]
    fn zero_effect_device_gives_pi_exactly_zero() {
        let y0a = [c(0.31, -1.7), c(2.2e-3, 4.1), c(-0.9, 0.05)];
        let y0b = [c(1.0e-2, 3.3), c(-7.0, 0.6), c(0.0, -0.25)];
        let w = SensorWeights::diagonal(&[1.0, 0.5, 0.25]).unwrap();
        let r = ParameterWeights::diagonal(&[ParameterCost {
            name: "m".into(),
            weight: 0.3,
            reference: 5.0,
        }])
        .unwrap();
        let index = PerformanceIndex::new(w, r, &[0.7, 0.3], &[&y0a, &y0b]).unwrap();
        // A device with no effect leaves every response unchanged, and has zero cost (g = 0).
        let v = index.evaluate(&[&y0a, &y0b], &[0.0]).unwrap();
        assert_eq!(v.pi_percent, 0.0);
        assert_eq!(v.j, v.j0);
        let flat: Vec<c64> = y0a.iter().chain(&y0b).copied().collect();
        assert_eq!(index.evaluate_flat(&flat, &[0.0]).unwrap().pi_percent, 0.0);
        // Halving every response gives J = J0/4: PI = −75 % up to rounding.
        let ha: Vec<c64> = y0a.iter().map(|v| v * 0.5).collect();
        let hb: Vec<c64> = y0b.iter().map(|v| v * 0.5).collect();
        let v = index.evaluate(&[&ha, &hb], &[0.0]).unwrap();
        assert!((v.pi_percent + 75.0).abs() < 1e-12);
        // The parameter cost adds 0.3·(5/5)² to J.
        let v = index.evaluate(&[&y0a, &y0b], &[5.0]).unwrap();
        assert!((v.parameter_part - 0.3).abs() < 1e-15);
        assert!((v.pi_percent - 30.0 / index.j0()).abs() < 1e-12);
    }

    #[test]
    fn load_cases_combine_with_weights() {
        let w = SensorWeights::diagonal(&[1.0]).unwrap();
        let index = PerformanceIndex::new(
            w,
            ParameterWeights::zero(0),
            &[2.0, 0.5],
            &[&[c(1.0, 0.0)], &[c(0.0, 2.0)]],
        )
        .unwrap();
        assert_eq!(index.j0(), 2.0 * 1.0 + 0.5 * 4.0);
        let v = index
            .evaluate(&[&[c(0.0, 0.5)], &[c(1.0, 1.0)]], &[])
            .unwrap();
        assert_eq!(v.j, 2.0 * 0.25 + 0.5 * 2.0);
    }

    #[test]
    fn input_errors_are_typed() {
        let w = SensorWeights::diagonal(&[1.0]).unwrap();
        assert!(matches!(
            PerformanceIndex::new(
                w.clone(),
                ParameterWeights::zero(0),
                &[1.0],
                &[&[c(0.0, 0.0)]]
            ),
            Err(ObjectiveError::ZeroReference { .. })
        ));
        assert!(matches!(
            PerformanceIndex::new(
                w.clone(),
                ParameterWeights::zero(0),
                &[-1.0],
                &[&[c(1.0, 0.0)]]
            ),
            Err(ObjectiveError::InvalidCaseWeight { case: 0, .. })
        ));
        let index =
            PerformanceIndex::new(w, ParameterWeights::zero(0), &[1.0], &[&[c(1.0, 0.0)]]).unwrap();
        assert!(matches!(
            index.evaluate(&[&[c(1.0, 0.0), c(1.0, 0.0)]], &[]),
            Err(ObjectiveError::LengthMismatch { .. })
        ));
        assert!(matches!(
            index.evaluate(&[&[c(1.0, 0.0)]], &[1.0]),
            Err(ObjectiveError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn frequency_weighted_equals_weighting_the_responses() {
        let l = Mat::from_fn(3, 3, |i, j| {
            c(1.0 + (i * j) as f64, 0.3 * i as f64 - 0.1 * j as f64)
        });
        let w = Mat::from_fn(3, 3, |i, j| {
            (0..3).map(|k| l[(k, i)].conj() * l[(k, j)]).sum::<c64>()
        });
        let w = SensorWeights::full(w).unwrap();
        let h = [c(0.5, 0.2), c(1.0, 0.0), c(-0.3, 0.9)];
        let y = [c(1.0, 1.0), c(2.0, -0.5), c(0.1, 0.4)];
        let yw: Vec<c64> = h.iter().zip(&y).map(|(a, b)| a * b).collect();
        let a = w.quadratic_form(&yw).unwrap();
        let b = w
            .frequency_weighted(&h)
            .unwrap()
            .quadratic_form(&y)
            .unwrap();
        assert!((a - b).abs() < 1e-13 * a);
    }
}
