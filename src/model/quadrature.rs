//! Composite Gauss-Legendre quadrature on panels whose ends include every segment boundary
//! (r/S, or the ends of a magnetisation pattern: where chi jumps), with exact per-panel integration matrices for the cumulative
//! integrals `Int_0^xi f` that the Gram form needs (docs/model.md M11-M17).

use super::params::ParamError;

/// Largest number of Gauss nodes per panel and of panels per segment accepted.
pub const MAX_NODES_PER_PANEL: usize = 64;
pub const MAX_PANELS_PER_SEGMENT: usize = 64;
/// Largest total number of nodes accepted (bounds the work of one right-hand side).
pub const MAX_TOTAL_NODES: usize = 4096;

/// Nodes per panel and panels per segment within their limits.
fn check_sizes(panels_per_segment: usize, per_panel: usize) -> Result<(), ParamError> {
    if per_panel == 0 || per_panel > MAX_NODES_PER_PANEL {
        return Err(ParamError::OutOfRange { name: "nodes per panel", value: per_panel as f64, range: "[1, 64]" });
    }
    if panels_per_segment == 0 || panels_per_segment > MAX_PANELS_PER_SEGMENT {
        return Err(ParamError::OutOfRange { name: "panels per segment", value: panels_per_segment as f64, range: "[1, 64]" });
    }
    Ok(())
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        // Tricomi's initial guess, then Newton.
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, z);
            dp = d;
            let dz = p / d;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(n, z);
        dp = if d != 0.0 { d } else { dp };
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// Legendre polynomial P_n(z) and its derivative.
fn legendre_and_derivative(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (z * p1 - p0) / (z * z - 1.0);
    (p1, d)
}

/// P_0..P_n at z.
fn legendre_all(n: usize, z: f64) -> Vec<f64> {
    let mut p = vec![0.0; n + 1];
    p[0] = 1.0;
    if n >= 1 {
        p[1] = z;
    }
    for k in 2..=n {
        p[k] = ((2 * k - 1) as f64 * z * p[k - 1] - (k - 1) as f64 * p[k - 2]) / k as f64;
    }
    p
}

/// Row r(x) with `Int_{-1}^x f ~ sum_j r_j(x) f(x_j)`, exact for polynomials of degree < n.
/// Uses `l_j = w_j sum_m (2m+1)/2 P_m(x_j) P_m` and `Int_{-1}^x P_m = (P_{m+1} - P_{m-1})/(2m+1)`.
fn partial_integration_row(x_nodes: &[f64], w_nodes: &[f64], x: f64) -> Vec<f64> {
    let n = x_nodes.len();
    let px = legendre_all(n, x);
    let mut integral = vec![0.0; n];
    integral[0] = x + 1.0;
    for m in 1..n {
        integral[m] = (px[m + 1] - px[m - 1]) / (2 * m + 1) as f64;
    }
    (0..n)
        .map(|j| {
            let pj = legendre_all(n, x_nodes[j]);
            w_nodes[j] * (0..n).map(|m| (2 * m + 1) as f64 / 2.0 * pj[m] * integral[m]).sum::<f64>()
        })
        .collect()
}

/// Which build of the hot loops runs (docs/integrators.md, "The right-hand side"): the one for
/// AVX, on x86_64 CPUs that have it, or the portable one. Both give the same bits: the same
/// operations in the same order, on four lanes or two, with no fused multiply-add.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernels {
    Portable,
    Avx,
}

impl Kernels {
    /// The fastest build this CPU runs.
    pub fn detect() -> Kernels {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx") {
            return Kernels::Avx;
        }
        Kernels::Portable
    }
}

/// The composite rule on [0, 1]: `panels` panels of `n` Gauss nodes each.
#[derive(Debug, Clone)]
pub struct Quadrature {
    /// Nodes xi_k in (0, 1), panel by panel.
    pub nodes: Vec<f64>,
    /// Weights W_k with `Int_0^1 f ~ sum_k W_k f(xi_k)`.
    pub weights: Vec<f64>,
    /// Nodes per panel.
    pub per_panel: usize,
    /// Panel end points, `edges[0] = 0`, `edges[last] = 1`.
    pub edges: Vec<f64>,
    /// The magnetisation segment (from 0) each panel lies in.
    pub panel_segment: Vec<usize>,
    /// Reference cumulative matrix on [-1, 1], column-major `n x n`: entry (k, j) is
    /// `Int_{-1}^{x_k} l_j` (column-major so that `cumulative` runs independent axpys).
    reference_cumulative: Vec<f64>,
    /// The same matrix row-major (so that `cumulative_transpose` runs axpys as well).
    reference_cumulative_rows: Vec<f64>,
    /// Gauss nodes and weights on [-1, 1].
    ref_nodes: Vec<f64>,
    ref_weights: Vec<f64>,
    /// The build of [`Quadrature::cumulative_columns`] and the model's evaluation that runs.
    pub(super) kernels: Kernels,
}

impl Quadrature {
    /// `panels_per_segment` equal panels in each of the `segments` magnetisation segments,
    /// `per_panel` Gauss nodes in each; every r/S is a panel end.
    pub fn new(segments: u32, panels_per_segment: usize, per_panel: usize) -> Result<Quadrature, ParamError> {
        check_sizes(panels_per_segment, per_panel)?;
        let panels = segments as usize * panels_per_segment;
        if panels * per_panel > MAX_TOTAL_NODES || segments == 0 {
            return Err(ParamError::OutOfRange { name: "total quadrature nodes", value: (panels * per_panel) as f64, range: "[1, 4096]" });
        }
        let edges: Vec<f64> = (0..=panels).map(|k| k as f64 / panels as f64).collect();
        let panel_segment = (0..panels).map(|p| p / panels_per_segment).collect();
        Ok(Quadrature::on_edges(edges, panel_segment, per_panel))
    }

    /// Panels aligned with the segments that end at `ends` (increasing, the last 1; docs/model.md
    /// M17-M18): segment r of length `L_r` gets `max(1, ceil(L_r S panels_per_segment))` equal
    /// panels for S segments, so that no panel is wider than those of S equal segments with
    /// `panels_per_segment` each (equal ends give exactly `panels_per_segment`), `per_panel`
    /// Gauss nodes in each.
    pub fn on_segments(ends: &[f64], panels_per_segment: usize, per_panel: usize) -> Result<Quadrature, ParamError> {
        check_sizes(panels_per_segment, per_panel)?;
        let width = 1.0 / (ends.len() * panels_per_segment) as f64;
        let (mut edges, mut panel_segment) = (vec![0.0], Vec::new());
        let mut a = 0.0;
        for (r, &b) in ends.iter().enumerate() {
            if !(b > a && b <= 1.0) || (r + 1 == ends.len() && b != 1.0) {
                return Err(ParamError::OutOfRange { name: "segment end", value: b, range: "increasing in (0, 1], the last 1" });
            }
            // The margin keeps rounding of (b - a) / width = panels_per_segment from adding a panel.
            let panels = ((b - a) / width - 1e-9).ceil().max(1.0) as usize;
            if (edges.len() - 1 + panels) * per_panel > MAX_TOTAL_NODES {
                return Err(ParamError::OutOfRange {
                    name: "total quadrature nodes",
                    value: ((edges.len() - 1 + panels) * per_panel) as f64,
                    range: "[1, 4096]",
                });
            }
            for j in 1..panels {
                edges.push(a + (b - a) * j as f64 / panels as f64);
            }
            edges.push(b);
            panel_segment.extend(std::iter::repeat_n(r, panels));
            a = b;
        }
        if panel_segment.is_empty() {
            return Err(ParamError::OutOfRange { name: "magnetisation segments", value: 0.0, range: "[1, 16]" });
        }
        Ok(Quadrature::on_edges(edges, panel_segment, per_panel))
    }

    /// The rule on the panels between consecutive `edges` (checked sizes).
    fn on_edges(edges: Vec<f64>, panel_segment: Vec<usize>, per_panel: usize) -> Quadrature {
        let panels = edges.len() - 1;
        let (xr, wr) = gauss_legendre(per_panel);
        let mut nodes = Vec::with_capacity(panels * per_panel);
        let mut weights = Vec::with_capacity(panels * per_panel);
        for p in 0..panels {
            let (a, b) = (edges[p], edges[p + 1]);
            let h = 0.5 * (b - a);
            for j in 0..per_panel {
                nodes.push(a + h * (xr[j] + 1.0));
                weights.push(h * wr[j]);
            }
        }
        let mut reference_cumulative = vec![0.0; per_panel * per_panel];
        for k in 0..per_panel {
            for (j, v) in partial_integration_row(&xr, &wr, xr[k]).into_iter().enumerate() {
                reference_cumulative[j * per_panel + k] = v;
            }
        }
        let mut reference_cumulative_rows = vec![0.0; per_panel * per_panel];
        for j in 0..per_panel {
            for k in 0..per_panel {
                reference_cumulative_rows[k * per_panel + j] = reference_cumulative[j * per_panel + k];
            }
        }
        Quadrature {
            nodes,
            weights,
            per_panel,
            edges,
            panel_segment,
            reference_cumulative,
            reference_cumulative_rows,
            ref_nodes: xr,
            ref_weights: wr,
            kernels: Kernels::detect(),
        }
    }

    /// Entry (k, j) of the reference cumulative matrix on [-1, 1]: `Int_{-1}^{x_k} l_j`.
    pub fn reference_entry(&self, k: usize, j: usize) -> f64 {
        self.reference_cumulative_rows[k * self.per_panel + j]
    }

    /// Run `kernels` (the portable build, or the AVX one where the CPU has it: a request for
    /// AVX on a CPU without it keeps the portable build); returns the build now in use.
    pub fn set_kernels(&mut self, kernels: Kernels) -> Kernels {
        self.kernels = if kernels == Kernels::Avx { Kernels::detect() } else { Kernels::Portable };
        self.kernels
    }

    /// The magnetisation segment (from 0) of node k.
    pub fn segment_of_node(&self, k: usize) -> usize {
        self.panel_segment[k / self.per_panel]
    }

    /// Total number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the rule has no nodes (never, for a rule built by `new`).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// `Int_0^1 f` from the values of f at the nodes.
    pub fn integrate(&self, f: &[f64]) -> f64 {
        self.weights.iter().zip(f).map(|(w, v)| w * v).sum()
    }

    /// `out[k] = Int_0^{xi_k} f` from the values of f at the nodes (exact per panel for
    /// polynomials of degree < nodes per panel). The panel sizes of the default quadratures
    /// (4-17 and 20 nodes for N = 1..32, S = 1..4) have fixed-size kernels here and in
    /// `cumulative_transpose` and `cumulative_columns`; other sizes run the generic ones.
    pub fn cumulative(&self, f: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.kernels == Kernels::Avx {
            // SAFETY: `kernels` is Avx only where the CPU has AVX (`Kernels::detect`).
            return unsafe { self.cumulative_avx(f, out) };
        }
        self.cumulative_any(f, out)
    }

    /// [`Quadrature::cumulative`] compiled for AVX (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn cumulative_avx(&self, f: &[f64], out: &mut [f64]) {
        self.cumulative_any(f, out)
    }

    /// The panel-size dispatch of [`Quadrature::cumulative`].
    #[inline(always)]
    fn cumulative_any(&self, f: &[f64], out: &mut [f64]) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.per_panel {
                    $($n => self.cumulative_fixed::<$n>(f, out),)*
                    _ => self.cumulative_dyn(f, out),
                }
            };
        }
        fixed!(4 5 6 7 8 9 10 11 12 13 14 15 16 17 20)
    }

    /// `cumulative` for a compile-time panel size: the column axpys unroll and vectorise.
    #[inline(always)]
    fn cumulative_fixed<const N: usize>(&self, f: &[f64], out: &mut [f64]) {
        let mut base = 0.0;
        let weights: &[f64; N] = self.ref_weights.as_slice().try_into().expect("N = per_panel");
        for (p, (fp, op)) in f.chunks_exact(N).zip(out.chunks_exact_mut(N)).enumerate() {
            let fp: &[f64; N] = fp.try_into().expect("chunks_exact(N)");
            let op: &mut [f64; N] = op.try_into().expect("chunks_exact_mut(N)");
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            let mut acc = [0.0f64; N];
            let mut total = 0.0;
            for (j, col) in self.reference_cumulative.chunks_exact(N).enumerate() {
                let col: &[f64; N] = col.try_into().expect("chunks_exact(N)");
                let fj = fp[j];
                total += weights[j] * fj;
                for k in 0..N {
                    acc[k] += col[k] * fj;
                }
            }
            for k in 0..N {
                op[k] = base + h * acc[k];
            }
            base += h * total;
        }
    }

    /// `cumulative` for any panel size.
    #[inline(always)]
    fn cumulative_dyn(&self, f: &[f64], out: &mut [f64]) {
        let n = self.per_panel;
        let mut base = 0.0;
        for (p, (fp, op)) in f.chunks_exact(n).zip(out.chunks_exact_mut(n)).enumerate() {
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            op.iter_mut().for_each(|o| *o = 0.0);
            let mut total = 0.0;
            // Column by column: independent accumulations per node (no long dependency chain).
            for (j, col) in self.reference_cumulative.chunks_exact(n).enumerate() {
                let fj = fp[j];
                total += self.ref_weights[j] * fj;
                for (o, c) in op.iter_mut().zip(col) {
                    *o += c * fj;
                }
            }
            for o in op.iter_mut() {
                *o = base + h * *o;
            }
            base += h * total;
        }
    }

    /// Cumulative integrals of `m` integrands at once (`m <= MAX_COLUMNS`), node-major:
    /// `f[k * m + c]` is integrand c at node k, `out` likewise. Per panel one small matrix
    /// product `R F` with the reference cumulative matrix R (docs/model.md M15), the work of
    /// every nested integral of a right-hand side in one pass.
    pub fn cumulative_columns(&self, f: &[f64], out: &mut [f64], m: usize) {
        assert!(m <= MAX_COLUMNS && f.len() == self.len() * m && out.len() == f.len(), "m columns of every node");
        #[cfg(target_arch = "x86_64")]
        if self.kernels == Kernels::Avx {
            // SAFETY: `kernels` is Avx only where the CPU has AVX (`Kernels::detect`).
            return unsafe { self.cumulative_columns_avx(f, out, m) };
        }
        self.cumulative_columns_any(f, out, m)
    }

    /// [`Quadrature::cumulative_columns`] compiled for AVX: the same operations in the same
    /// order on four lanes instead of two (no fused multiply-add), so bit-identical results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn cumulative_columns_avx(&self, f: &[f64], out: &mut [f64], m: usize) {
        self.cumulative_columns_any(f, out, m)
    }

    /// The panel-size dispatch of [`Quadrature::cumulative_columns`].
    #[inline(always)]
    fn cumulative_columns_any(&self, f: &[f64], out: &mut [f64], m: usize) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.per_panel {
                    $($n => self.cumulative_columns_fixed::<$n>(f, out, m),)*
                    _ => self.cumulative_columns_dyn(f, out, m),
                }
            };
        }
        fixed!(4 5 6 7 8 9 10 11 12 13 14 15 16 17 20)
    }

    /// `cumulative_columns` for a compile-time panel size: column blocks of 8, 4, 2 and 1.
    #[inline(always)]
    fn cumulative_columns_fixed<const P: usize>(&self, f: &[f64], out: &mut [f64], m: usize) {
        let rows: &[f64] = &self.reference_cumulative_rows;
        let weights: &[f64; P] = self.ref_weights.as_slice().try_into().expect("P = per_panel");
        let mut base = [0.0f64; MAX_COLUMNS];
        for (p, (fp, op)) in f.chunks_exact(P * m).zip(out.chunks_exact_mut(P * m)).enumerate() {
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            let mut c0 = 0;
            while m - c0 >= 8 {
                columns_block::<P, 8>(rows, weights, h, fp, op, m, c0, &mut base);
                c0 += 8;
            }
            if m - c0 >= 4 {
                columns_block::<P, 4>(rows, weights, h, fp, op, m, c0, &mut base);
                c0 += 4;
            }
            if m - c0 >= 2 {
                columns_block::<P, 2>(rows, weights, h, fp, op, m, c0, &mut base);
                c0 += 2;
            }
            if m - c0 == 1 {
                columns_block::<P, 1>(rows, weights, h, fp, op, m, c0, &mut base);
            }
        }
    }

    /// `cumulative_columns` for any panel size.
    #[inline(always)]
    fn cumulative_columns_dyn(&self, f: &[f64], out: &mut [f64], m: usize) {
        let n = self.per_panel;
        let mut base = [0.0f64; MAX_COLUMNS];
        let mut total = [0.0f64; MAX_COLUMNS];
        for (p, (fp, op)) in f.chunks_exact(n * m).zip(out.chunks_exact_mut(n * m)).enumerate() {
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            for (o, row) in op.chunks_exact_mut(m).zip(self.reference_cumulative_rows.chunks_exact(n)) {
                o.fill(0.0);
                for (fj, r) in fp.chunks_exact(m).zip(row) {
                    for (oc, fc) in o.iter_mut().zip(fj) {
                        *oc += r * fc;
                    }
                }
                for (oc, b) in o.iter_mut().zip(&base[..m]) {
                    *oc = b + h * *oc;
                }
            }
            total[..m].fill(0.0);
            for (fj, wj) in fp.chunks_exact(m).zip(&self.ref_weights) {
                for (t, fc) in total[..m].iter_mut().zip(fj) {
                    *t += wj * fc;
                }
            }
            for (b, t) in base[..m].iter_mut().zip(&total[..m]) {
                *b += h * t;
            }
        }
    }

    /// `out = C^T x`, the adjoint of [`Quadrature::cumulative`] (`sum_k x_k (C f)_k =
    /// sum_j f_j out_j`): swaps the order of a nested integral, `Int_0^1 x(s) Int_0^s f =
    /// Int_0^1 f(s) Int_s^1 x`, so a sum of many weighted cumulative integrals costs one
    /// transposed cumulative (used by the Jacobian, src/model/jacobian.rs).
    pub fn cumulative_transpose(&self, x: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.kernels == Kernels::Avx {
            // SAFETY: `kernels` is Avx only where the CPU has AVX (`Kernels::detect`).
            return unsafe { self.cumulative_transpose_avx(x, out) };
        }
        self.cumulative_transpose_any(x, out)
    }

    /// [`Quadrature::cumulative_transpose`] compiled for AVX (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn cumulative_transpose_avx(&self, x: &[f64], out: &mut [f64]) {
        self.cumulative_transpose_any(x, out)
    }

    /// The panel-size dispatch of [`Quadrature::cumulative_transpose`].
    #[inline(always)]
    fn cumulative_transpose_any(&self, x: &[f64], out: &mut [f64]) {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.per_panel {
                    $($n => self.cumulative_transpose_fixed::<$n>(x, out),)*
                    _ => self.cumulative_transpose_dyn(x, out),
                }
            };
        }
        fixed!(4 5 6 7 8 9 10 11 12 13 14 15 16 17 20)
    }

    /// `cumulative_transpose` for a compile-time panel size: row axpys that unroll and vectorise.
    #[inline(always)]
    fn cumulative_transpose_fixed<const N: usize>(&self, x: &[f64], out: &mut [f64]) {
        let weights: &[f64; N] = self.ref_weights.as_slice().try_into().expect("N = per_panel");
        let panels = self.edges.len() - 1;
        let mut later = 0.0;
        for p in (0..panels).rev() {
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            let xp: &[f64; N] = x[p * N..(p + 1) * N].try_into().expect("panel of N nodes");
            let op: &mut [f64; N] = (&mut out[p * N..(p + 1) * N]).try_into().expect("panel of N nodes");
            let mut acc = [0.0f64; N];
            let mut total = 0.0;
            for (k, row) in self.reference_cumulative_rows.chunks_exact(N).enumerate() {
                let row: &[f64; N] = row.try_into().expect("chunks_exact(N)");
                let xk = xp[k];
                total += xk;
                for j in 0..N {
                    acc[j] += row[j] * xk;
                }
            }
            for j in 0..N {
                op[j] = h * (acc[j] + weights[j] * later);
            }
            later += total;
        }
    }

    /// `cumulative_transpose` for any panel size.
    #[inline(always)]
    fn cumulative_transpose_dyn(&self, x: &[f64], out: &mut [f64]) {
        let n = self.per_panel;
        let panels = self.edges.len() - 1;
        // Sum of x over the nodes of the panels after the current one.
        let mut later = 0.0;
        for p in (0..panels).rev() {
            let h = 0.5 * (self.edges[p + 1] - self.edges[p]);
            let (xp, op) = (&x[p * n..(p + 1) * n], &mut out[p * n..(p + 1) * n]);
            for ((o, col), wj) in op.iter_mut().zip(self.reference_cumulative.chunks_exact(n)).zip(&self.ref_weights) {
                *o = h * (super::dynamics::dot2(col, xp) + wj * later);
            }
            later += xp.iter().sum::<f64>();
        }
    }

    /// Dense matrix R (rows = `points`, columns = nodes, row-major) with
    /// `Int_0^{x} f ~ sum_k R[x][k] f(xi_k)` for arbitrary points x in [0, 1].
    pub fn integration_matrix(&self, points: &[f64]) -> Vec<f64> {
        let q = self.len();
        let n = self.per_panel;
        let panels = self.edges.len() - 1;
        let mut r = vec![0.0; points.len() * q];
        for (i, &x) in points.iter().enumerate() {
            let x = x.clamp(0.0, 1.0);
            let row = &mut r[i * q..(i + 1) * q];
            for p in 0..panels {
                let (a, b) = (self.edges[p], self.edges[p + 1]);
                let h = 0.5 * (b - a);
                if x >= b {
                    for j in 0..n {
                        row[p * n + j] = h * self.ref_weights[j];
                    }
                } else if x > a {
                    let t = (x - a) / h - 1.0;
                    let part = partial_integration_row(&self.ref_nodes, &self.ref_weights, t);
                    for j in 0..n {
                        row[p * n + j] = h * part[j];
                    }
                }
            }
        }
        r
    }
}

/// Most integrands [`Quadrature::cumulative_columns`] takes at once (2N + 2 for N <= 32, with room).
pub const MAX_COLUMNS: usize = 72;

/// Columns `c0..c0 + W` of one panel of [`Quadrature::cumulative_columns`]: `out = base + h R f`,
/// four nodes at a time (each row of f loaded once for the four), then `base += h sum_j w_j f_j`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn columns_block<const P: usize, const W: usize>(
    rows: &[f64],
    weights: &[f64; P],
    h: f64,
    fp: &[f64],
    op: &mut [f64],
    m: usize,
    c0: usize,
    base: &mut [f64; MAX_COLUMNS],
) {
    let b: [f64; W] = base[c0..c0 + W].try_into().expect("W columns");
    // The panel's block of f gathered once, so that the products run over fixed-size arrays.
    let mut fb = [[0.0f64; W]; P];
    for (x, row) in fb.iter_mut().zip(fp.chunks_exact(m)) {
        *x = row[c0..c0 + W].try_into().expect("W columns");
    }
    let (pairs, last) = rows[..P * P].as_chunks::<P>();
    debug_assert!(last.is_empty());
    let mut out_rows = op.chunks_exact_mut(m);
    let mut k = 0;
    while k + 4 <= P {
        let mut acc = [[0.0f64; W]; 4];
        for j in 0..P {
            let fj = &fb[j];
            for (a, r) in acc.iter_mut().zip(&pairs[k..k + 4]) {
                let x = r[j];
                for c in 0..W {
                    a[c] += x * fj[c];
                }
            }
        }
        for a in acc {
            let o = out_rows.next().expect("P rows");
            let o: &mut [f64; W] = (&mut o[c0..c0 + W]).try_into().expect("W columns");
            for c in 0..W {
                o[c] = b[c] + h * a[c];
            }
        }
        k += 4;
    }
    while k < P {
        let r0 = &pairs[k];
        let mut a0 = [0.0f64; W];
        for j in 0..P {
            let (fj, x0) = (&fb[j], r0[j]);
            for c in 0..W {
                a0[c] += x0 * fj[c];
            }
        }
        let o = out_rows.next().expect("P rows");
        let o: &mut [f64; W] = (&mut o[c0..c0 + W]).try_into().expect("W columns");
        for c in 0..W {
            o[c] = b[c] + h * a0[c];
        }
        k += 1;
    }
    let mut total = [0.0f64; W];
    for (fj, wj) in fb.iter().zip(weights) {
        for c in 0..W {
            total[c] += wj * fj[c];
        }
    }
    for c in 0..W {
        base[c0 + c] = b[c] + h * total[c];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_weights_sum_and_exactness() {
        for n in 1..=40 {
            let (x, w) = gauss_legendre(n);
            let s: f64 = w.iter().sum();
            assert!((s - 2.0).abs() < 1e-13, "n = {n}: {s}");
            // exact for x^(2n-2)
            let d = 2 * n - 2;
            let exact = if d % 2 == 0 { 2.0 / (d as f64 + 1.0) } else { 0.0 };
            let approx: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(d as i32)).sum();
            assert!((approx - exact).abs() < 1e-13, "n = {n}");
        }
    }

    #[test]
    fn cumulative_is_exact_for_polynomials_and_converges_for_smooth() {
        let q = Quadrature::new(3, 2, 6).unwrap();
        let f: Vec<f64> = q.nodes.iter().map(|x| 3.0 * x * x - 2.0 * x.powi(5)).collect();
        let mut out = vec![0.0; q.len()];
        q.cumulative(&f, &mut out);
        for (x, o) in q.nodes.iter().zip(&out) {
            let exact = x.powi(3) - x.powi(6) / 3.0;
            assert!((o - exact).abs() < 1e-14, "{x}: {o} vs {exact}");
        }
        let q = Quadrature::new(1, 1, 16).unwrap();
        // Interpolation-limited: the error bound (omega/2)^16 / 16! is 3e-11 for omega = 3.
        let f: Vec<f64> = q.nodes.iter().map(|x| (3.0 * x).cos()).collect();
        let mut out = vec![0.0; q.len()];
        q.cumulative(&f, &mut out);
        for (x, o) in q.nodes.iter().zip(&out) {
            assert!((o - (3.0 * x).sin() / 3.0).abs() < 1e-11, "{x}: {o}");
        }
    }

    #[test]
    fn cumulative_columns_equal_one_cumulative_per_column() {
        // Fixed-size kernels (odd and even panel sizes) and the generic one (40 nodes a panel);
        // m = 1..=15 exercises every block width (8, 4, 2, 1) and their combinations.
        for (segments, panels, per_panel) in [(1, 1, 17), (3, 2, 6), (2, 3, 16), (1, 2, 40)] {
            let q = Quadrature::new(segments, panels, per_panel).unwrap();
            let nq = q.len();
            for m in 1..=15 {
                let f: Vec<f64> = (0..nq * m).map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0).collect();
                let mut out = vec![0.0; nq * m];
                q.cumulative_columns(&f, &mut out, m);
                for c in 0..m {
                    let column: Vec<f64> = (0..nq).map(|k| f[k * m + c]).collect();
                    let mut one = vec![0.0; nq];
                    q.cumulative(&column, &mut one);
                    for k in 0..nq {
                        assert!((out[k * m + c] - one[k]).abs() <= 1e-14, "{per_panel} nodes, m = {m}, column {c}, node {k}");
                    }
                }
            }
        }
    }

    #[test]
    fn cumulative_transpose_is_the_adjoint() {
        // Fixed-size kernel (7 nodes per panel) and the generic one (40).
        for (segments, panels, nodes) in [(2, 3, 7), (1, 2, 40)] {
            transpose_is_the_adjoint(&Quadrature::new(segments, panels, nodes).unwrap());
        }
    }

    fn transpose_is_the_adjoint(q: &Quadrature) {
        let f: Vec<f64> = q.nodes.iter().map(|x| (2.0 * x).sin() + x).collect();
        let x: Vec<f64> = q.nodes.iter().map(|x| (5.0 * x).cos() - x * x).collect();
        let (mut cf, mut ctx) = (vec![0.0; q.len()], vec![0.0; q.len()]);
        q.cumulative(&f, &mut cf);
        q.cumulative_transpose(&x, &mut ctx);
        let lhs: f64 = x.iter().zip(&cf).map(|(a, b)| a * b).sum();
        let rhs: f64 = f.iter().zip(&ctx).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-14 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
        // With W x = w: Int_s^1 of a constant 1 is 1 - s at the nodes.
        let ones: Vec<f64> = q.weights.clone();
        q.cumulative_transpose(&ones, &mut ctx);
        for ((o, w), s) in ctx.iter().zip(&q.weights).zip(&q.nodes) {
            assert!((o / w - (1.0 - s)).abs() < 1e-13, "{s}: {}", o / w);
        }
    }

    #[test]
    fn panels_align_with_segments() {
        let q = Quadrature::new(3, 2, 4).unwrap();
        for r in 0..=3 {
            let b = r as f64 / 3.0;
            assert!(q.edges.iter().any(|e| (e - b).abs() < 1e-15), "edge {b} missing");
        }
    }

    #[test]
    fn integration_matrix_at_points() {
        let q = Quadrature::new(2, 1, 10).unwrap();
        let pts: Vec<f64> = (0..=20).map(|k| k as f64 / 20.0).collect();
        let r = q.integration_matrix(&pts);
        let f: Vec<f64> = q.nodes.iter().map(|x| (3.0 * x).exp()).collect();
        for (i, x) in pts.iter().enumerate() {
            let v: f64 = (0..q.len()).map(|k| r[i * q.len() + k] * f[k]).sum();
            assert!((v - ((3.0 * x).exp() - 1.0) / 3.0).abs() < 1e-11, "{x}");
        }
    }

    #[test]
    fn rejects_unbounded_sizes() {
        assert!(Quadrature::new(1, 1, 0).is_err());
        assert!(Quadrature::new(64, 64, 64).is_err());
        assert!(Quadrature::on_segments(&[0.5, 1.0], 64, 64).is_err());
        assert!(Quadrature::on_segments(&[0.5, 0.4, 1.0], 1, 8).is_err());
        assert!(Quadrature::on_segments(&[0.5, 0.9], 1, 8).is_err());
        assert!(Quadrature::on_segments(&[], 1, 8).is_err());
        assert!(Quadrature::on_segments(&[f64::NAN, 1.0], 1, 8).is_err());
    }

    /// Unequal segments: every end is a panel end, every panel lies in one segment and is no
    /// wider than 1/(S panels_per_segment); equal ends give the rule of `new` (to rounding of
    /// the ends); the rule integrates and is adjoint as before.
    #[test]
    fn panels_align_with_unequal_segments() {
        let ends = [0.05, 0.35, 0.36, 1.0];
        for pps in [1, 2, 3] {
            let q = Quadrature::on_segments(&ends, pps, 6).unwrap();
            let width = 1.0 / (ends.len() * pps) as f64;
            assert_eq!(q.panel_segment.len(), q.edges.len() - 1);
            for (p, w) in q.edges.windows(2).enumerate() {
                let r = q.panel_segment[p];
                let a = if r == 0 { 0.0 } else { ends[r - 1] };
                assert!(w[0] >= a && w[1] <= ends[r] && w[1] - w[0] <= width * (1.0 + 1e-12), "panel {p}: {w:?}");
            }
            for e in ends {
                assert!(q.edges.contains(&e), "end {e}");
            }
            for k in 0..q.len() {
                let r = q.segment_of_node(k);
                assert!(q.nodes[k] < ends[r] && (r == 0 || q.nodes[k] > ends[r - 1]));
            }
            let f: Vec<f64> = q.nodes.iter().map(|x| 3.0 * x * x - 2.0 * x.powi(5)).collect();
            assert!((q.integrate(&f) - 2.0 / 3.0).abs() < 1e-14);
            transpose_is_the_adjoint(&q);
        }
        let equal = Quadrature::on_segments(&[1.0 / 3.0, 2.0 / 3.0, 1.0], 2, 5).unwrap();
        let paper = Quadrature::new(3, 2, 5).unwrap();
        assert_eq!((equal.len(), &equal.panel_segment), (paper.len(), &paper.panel_segment));
        for (a, b) in equal.nodes.iter().zip(&paper.nodes) {
            assert!((a - b).abs() < 1e-15);
        }
    }
}
