//! Piecewise-constant distributions on [0, 1) and [0, 1)², sampled by
//! inverting their CDFs (pbrt-v4 §A.1, "Sampling 2D functions"): the
//! environment map's importance sampling.

/// A piecewise-constant density on [0, 1) over `n` equal cells.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// the function's value per cell (≥ 0)
    func: Vec<f32>,
    /// CDF at the cell boundaries: `cdf[0] = 0`, `cdf[n] = 1`
    cdf: Vec<f32>,
    /// the function's integral over [0, 1)
    integral: f64,
}

impl Distribution1D {
    /// The density proportional to `func`; uniform if `func` is all zero.
    pub fn new(func: Vec<f32>) -> Distribution1D {
        let n = func.len().max(1);
        let integral: f64 = func.iter().map(|&f| f.max(0.0) as f64).sum::<f64>() / n as f64;
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f32);
        let mut acc = 0.0f64;
        for i in 0..n {
            acc += if integral > 0.0 {
                func.get(i).map_or(0.0, |&f| f.max(0.0) as f64) / n as f64 / integral
            } else {
                1.0 / n as f64
            };
            cdf.push(acc as f32);
        }
        cdf[n] = 1.0;
        let func = if integral > 0.0 { func } else { vec![1.0; n] };
        Distribution1D {
            func,
            cdf,
            integral: if integral > 0.0 { integral } else { 1.0 },
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// True if the distribution has no cells (never: `new` makes at least one).
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// The function's integral over [0, 1).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Density at `x` in [0, 1).
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.func.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        (self.func[i].max(0.0) as f64 / self.integral) as f32
    }

    /// Maps `u` in [0, 1) to `(x, pdf(x), cell)`.
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        // The last boundary ≤ u, among cells of non-zero width.
        let i = (self.cdf.partition_point(|&c| c <= u) - 1).min(n - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let du = if width > 0.0 {
            ((u - self.cdf[i]) / width).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let x = ((i as f32 + du) / n as f32).min(1.0 - f32::EPSILON / 2.0);
        let pdf = (self.func[i].max(0.0) as f64 / self.integral) as f32;
        (x, pdf, i)
    }
}

/// A piecewise-constant density on [0, 1)² over a `width × height` grid:
/// a marginal density over rows, and one conditional density per row.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The density proportional to `func` (row-major, `width × height`).
    pub fn new(func: &[f32], width: usize, height: usize) -> Distribution2D {
        assert_eq!(func.len(), width * height, "Distribution2D: grid size");
        let rows: Vec<Distribution1D> = func
            .chunks(width)
            .map(|r| Distribution1D::new(r.to_vec()))
            .collect();
        let all_zero = func.iter().all(|&f| !(f > 0.0));
        let marginal = Distribution1D::new(
            rows.iter()
                .map(|r| if all_zero { 1.0 } else { r.integral() as f32 })
                .collect(),
        );
        Distribution2D { rows, marginal }
    }

    /// Maps `(u1, u2)` to a point `(x, y)` (x along a row) and its density.
    #[inline]
    pub fn sample(&self, u1: f32, u2: f32) -> ([f32; 2], f32) {
        let (y, pdf_y, j) = self.marginal.sample(u2);
        let (x, pdf_x, _) = self.rows[j].sample(u1);
        ([x, y], pdf_x * pdf_y)
    }

    /// Density at `(x, y)`.
    #[inline]
    pub fn pdf(&self, x: f32, y: f32) -> f32 {
        let h = self.rows.len();
        let j = ((y * h as f32) as usize).min(h - 1);
        self.marginal.pdf(y) * self.rows[j].pdf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_land_in_proportion_and_pdf_agrees() {
        let d = Distribution1D::new(vec![0.0, 1.0, 3.0, 0.0]);
        assert!((d.integral() - 1.0).abs() < 1e-9);
        let mut counts = [0usize; 4];
        let n = 4000;
        for k in 0..n {
            let u = (k as f32 + 0.5) / n as f32;
            let (x, pdf, i) = d.sample(u);
            assert!((0.0..1.0).contains(&x));
            assert_eq!(i, (x * 4.0) as usize);
            assert_eq!(pdf, d.pdf(x));
            counts[i] += 1;
        }
        assert_eq!(counts, [0, 1000, 3000, 0]);
    }

    #[test]
    fn a_zero_function_is_uniform_and_2d_pdf_integrates_to_one() {
        let d = Distribution1D::new(vec![0.0; 5]);
        assert!((d.pdf(0.3) - 1.0).abs() < 1e-6);
        let f = [0.0, 2.0, 1.0, 0.5, 0.0, 4.0];
        let d2 = Distribution2D::new(&f, 3, 2);
        let mut sum = 0.0;
        for j in 0..2 {
            for i in 0..3 {
                sum += d2.pdf((i as f32 + 0.5) / 3.0, (j as f32 + 0.5) / 2.0) / 6.0;
            }
        }
        assert!((sum - 1.0).abs() < 1e-5, "{sum}");
        let ([x, y], pdf) = d2.sample(0.7, 0.9);
        assert!((pdf - d2.pdf(x, y)).abs() < 1e-5 * pdf);
        assert!(f[(y * 2.0) as usize * 3 + (x * 3.0) as usize] > 0.0);
    }
}
