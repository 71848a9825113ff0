//! The linear algebra of the implicit methods: factorising `A = I + s J` (`s = −γ h`) for a
//! Jacobian `J` and solving with it, dense or with the system's block structure.
//!
//! A mechanical system with many parts that couple only through one body has a *bordered
//! block-diagonal* Jacobian: index sets ("blocks", a wheel's coordinates and rates) whose rows
//! and columns couple only to themselves and to the remaining indices (the "border", the body),
//! never to another block. [`OdeSystem::jacobian_blocks`](super::OdeSystem::jacobian_blocks)
//! declares them. The factorisation then eliminates each block on its own (a small dense LU per
//! block with partial pivoting), forms the Schur complement of the border `S = A_BB − Σ_k A_Bk
//! A_kk⁻¹ A_kB` and factorises it: `O(K (s³ + s² b + s b²) + b³)` for `K` blocks of size `s` and
//! a border of size `b` — linear in the number of blocks — instead of the dense `O(n³)`.
//! Components that enter no right-hand side ([`OdeSystem::enters_rhs`](super::OdeSystem::enters_rhs)
//! false: accumulated integrals, travels) have zero Jacobian columns, so their unknowns follow
//! by substitution after the rest is solved; they take no part in the factorisation.
//!
//! When a block's pivot vanishes (the block of `A` is singular although `A` may not be), the
//! factorisation falls back to the dense LU of the whole matrix for that step, so the structure
//! never costs robustness. Entries of `J` outside the declared structure are ignored.

use super::{first_non_finite, OdeSystem, Stats};

/// In-place LU factorisation with partial pivoting of the row-major `n × n` matrix `a`
/// (`P a = L U`, unit lower `L` below the diagonal, `U` on and above it). Returns the column of
/// a zero or non-finite pivot as the error.
pub(crate) fn lu_factorise(a: &mut [f64], piv: &mut [usize], n: usize) -> Result<(), usize> {
    for k in 0..n {
        let (mut p, mut best) = (k, a[k * n + k].abs());
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                (p, best) = (i, v);
            }
        }
        piv[k] = p;
        if !(best.is_finite() && best > 0.0) {
            return Err(k);
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[k * n + k];
        let (top, bottom) = a.split_at_mut((k + 1) * n);
        let pivot_tail = &top[k * n + k + 1..(k + 1) * n];
        for row in bottom.chunks_exact_mut(n) {
            let (head, tail) = row.split_at_mut(k + 1);
            let l = head[k] * inv;
            head[k] = l;
            // The Jacobians of mechanical systems are sparse: most eliminations are no-ops.
            if l != 0.0 {
                for (r, p) in tail.iter_mut().zip(pivot_tail) {
                    *r -= l * p;
                }
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` in place (`b` becomes `x`) with the factors of [`lu_factorise`].
pub(crate) fn lu_solve(a: &[f64], piv: &[usize], n: usize, b: &mut [f64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 1..n {
        let row = &a[i * n..i * n + i];
        let s: f64 = row.iter().zip(&b[..i]).map(|(l, x)| l * x).sum();
        b[i] -= s;
    }
    for i in (0..n).rev() {
        let row = &a[i * n..(i + 1) * n];
        let s: f64 = row[i + 1..]
            .iter()
            .zip(&b[i + 1..])
            .map(|(u, x)| u * x)
            .sum();
        b[i] = (b[i] - s) / row[i];
    }
}

/// The bordered block-diagonal elimination of `A = I + s J` (see the [module
/// documentation](self)). All storage is allocated by [`Structured::new`].
#[derive(Clone, Debug)]
struct Structured {
    /// Border indices that enter the right-hand side (size `b`).
    border: Vec<usize>,
    /// Border indices that do not (their columns of `J` are zero): rows over every unknown.
    border_q: Vec<usize>,
    /// Block `k`'s indices that enter the right-hand side: `blk[off[k]..off[k + 1]]`.
    blk: Vec<usize>,
    off: Vec<usize>,
    /// Block `k`'s indices that do not: `blk_q[off_q[k]..off_q[k + 1]]`.
    blk_q: Vec<usize>,
    off_q: Vec<usize>,
    /// Block `k`'s rows `[A_kk | A_kB]` (`s_k × (s_k + b)`, row-major) at `aug_off[k]`,
    /// eliminated in place: the LU factors of `A_kk` on the left, `X_k = A_kk⁻¹ A_kB` on the
    /// right.
    aug: Vec<f64>,
    aug_off: Vec<usize>,
    /// The blocks' row permutations (at `off[k]`).
    piv: Vec<usize>,
    /// `A_Bk` (border rows, block columns): at `off[k] * b`, `b × s_k`, row-major.
    a_bk: Vec<f64>,
    /// The Schur complement of the border, factorised, and its permutation.
    schur: Vec<f64>,
    schur_piv: Vec<usize>,
    /// The quadrature rows: for `blk_q` over `blk_k ∪ border`, then for `border_q` over every
    /// unknown (`blk`, then `border`), the entries of `A` (= `s J`).
    q_rows: Vec<f64>,
    /// Scratch: a block's part of the right-hand side, the border residual.
    tmp: Vec<f64>,
    tmp_b: Vec<f64>,
}

impl Structured {
    /// The elimination for `n` unknowns, `blocks` (disjoint, in `0..n`) and the columns that
    /// enter the right-hand side; `None` when the blocks are not valid or give no gain.
    fn new(n: usize, blocks: &[Vec<usize>], enters: &[bool]) -> Option<Structured> {
        let mut owner = vec![usize::MAX; n];
        for (k, b) in blocks.iter().enumerate() {
            for &i in b {
                if i >= n || owner[i] != usize::MAX {
                    return None;
                }
                owner[i] = k;
            }
        }
        let enters = |i: usize| enters.get(i).copied().unwrap_or(true);
        let border: Vec<usize> = (0..n)
            .filter(|&i| owner[i] == usize::MAX && enters(i))
            .collect();
        let border_q: Vec<usize> = (0..n)
            .filter(|&i| owner[i] == usize::MAX && !enters(i))
            .collect();
        let nb = border.len();
        let (mut blk, mut off, mut blk_q, mut off_q, mut aug_off) =
            (Vec::new(), vec![0], Vec::new(), vec![0], vec![0]);
        for b in blocks {
            blk.extend(b.iter().copied().filter(|&i| enters(i)));
            blk_q.extend(b.iter().copied().filter(|&i| !enters(i)));
            off.push(blk.len());
            off_q.push(blk_q.len());
            let s = off[off.len() - 1] - off[off.len() - 2];
            aug_off.push(aug_off[aug_off.len() - 1] + s * (s + nb));
        }
        if blocks.is_empty() || blk.is_empty() {
            return None;
        }
        let n_dyn = nb + blk.len();
        let mut q_len = border_q.len() * n_dyn;
        for k in 0..blocks.len() {
            q_len += (off_q[k + 1] - off_q[k]) * (off[k + 1] - off[k] + nb);
        }
        let s_max = (0..blocks.len())
            .map(|k| off[k + 1] - off[k])
            .max()
            .unwrap_or(0);
        Some(Structured {
            aug: vec![0.0; aug_off[aug_off.len() - 1]],
            aug_off,
            piv: vec![0; blk.len()],
            a_bk: vec![0.0; blk.len() * nb],
            schur: vec![0.0; nb * nb],
            schur_piv: vec![0; nb],
            q_rows: vec![0.0; q_len],
            tmp: vec![0.0; s_max],
            tmp_b: vec![0.0; nb],
            border,
            border_q,
            blk,
            off,
            blk_q,
            off_q,
        })
    }

    fn blocks(&self) -> usize {
        self.off.len() - 1
    }

    /// Factorises `A = I + s J` (`jac` row-major `n × n`). Returns the index (into `0..n`) of a
    /// zero or non-finite pivot.
    fn factorise(&mut self, jac: &[f64], n: usize, s: f64) -> Result<(), usize> {
        let nb = self.border.len();
        let a = |i: usize, j: usize| s * jac[i * n + j] + if i == j { 1.0 } else { 0.0 };
        // The Schur complement starts as A_BB.
        for (r, &i) in self.border.iter().enumerate() {
            let row = &jac[i * n..(i + 1) * n];
            for (c, &j) in self.border.iter().enumerate() {
                self.schur[r * nb + c] = s * row[j] + if r == c { 1.0 } else { 0.0 };
            }
        }
        for k in 0..self.blocks() {
            let (o0, o1) = (self.off[k], self.off[k + 1]);
            let sk = o1 - o0;
            let w = sk + nb;
            let idx = &self.blk[o0..o1];
            let m = &mut self.aug[self.aug_off[k]..self.aug_off[k + 1]];
            for (r, &i) in idx.iter().enumerate() {
                let row = &mut m[r * w..(r + 1) * w];
                for (c, &j) in idx.iter().enumerate() {
                    row[c] = a(i, j);
                }
                let jrow = &jac[i * n..(i + 1) * n];
                for (c, &j) in self.border.iter().enumerate() {
                    row[sk + c] = s * jrow[j];
                }
            }
            // Gaussian elimination of [A_kk | A_kB] with partial pivoting in A_kk.
            let piv = &mut self.piv[o0..o1];
            for p in 0..sk {
                let (mut best_r, mut best) = (p, m[p * w + p].abs());
                for r in p + 1..sk {
                    let v = m[r * w + p].abs();
                    if v > best {
                        (best_r, best) = (r, v);
                    }
                }
                piv[p] = best_r;
                if !(best.is_finite() && best > 0.0) {
                    return Err(idx[p]);
                }
                if best_r != p {
                    for c in 0..w {
                        m.swap(p * w + c, best_r * w + c);
                    }
                }
                let inv = 1.0 / m[p * w + p];
                let (top, bottom) = m.split_at_mut((p + 1) * w);
                let prow = &top[p * w + p + 1..(p + 1) * w];
                for row in bottom.chunks_exact_mut(w).take(sk - p - 1) {
                    let (head, tail) = row.split_at_mut(p + 1);
                    let l = head[p] * inv;
                    head[p] = l;
                    if l != 0.0 {
                        for (x, y) in tail.iter_mut().zip(prow) {
                            *x -= l * y;
                        }
                    }
                }
            }
            // Back substitution on the right: X_k = U⁻¹ (L⁻¹ P A_kB).
            for r in (0..sk).rev() {
                let (top, bottom) = m.split_at_mut((r + 1) * w);
                let row = &mut top[r * w..];
                for (q, lower) in bottom.chunks_exact(w).enumerate() {
                    let u = row[r + 1 + q];
                    if u != 0.0 {
                        for (x, y) in row[sk..].iter_mut().zip(&lower[sk..]) {
                            *x -= u * y;
                        }
                    }
                }
                let inv = 1.0 / row[r];
                for x in &mut row[sk..] {
                    *x *= inv;
                }
            }
            // A_Bk kept for the solve; S −= A_Bk X_k.
            let a_bk = &mut self.a_bk[o0 * nb..o1 * nb];
            for (r, &i) in self.border.iter().enumerate() {
                let jrow = &jac[i * n..(i + 1) * n];
                let arow = &mut a_bk[r * sk..(r + 1) * sk];
                for (c, &j) in idx.iter().enumerate() {
                    arow[c] = s * jrow[j];
                }
                let srow = &mut self.schur[r * nb..(r + 1) * nb];
                for (q, &am) in arow.iter().enumerate() {
                    if am != 0.0 {
                        for (sv, xv) in srow.iter_mut().zip(&m[q * w + sk..(q + 1) * w]) {
                            *sv -= am * xv;
                        }
                    }
                }
            }
        }
        lu_factorise(&mut self.schur, &mut self.schur_piv, nb).map_err(|p| self.border[p])?;
        // The quadrature rows (their diagonal is 1, their other entries s J).
        let mut at = 0;
        for k in 0..self.blocks() {
            for &i in &self.blk_q[self.off_q[k]..self.off_q[k + 1]] {
                let jrow = &jac[i * n..(i + 1) * n];
                for &j in self.blk[self.off[k]..self.off[k + 1]]
                    .iter()
                    .chain(&self.border)
                {
                    self.q_rows[at] = s * jrow[j];
                    at += 1;
                }
            }
        }
        for &i in &self.border_q {
            let jrow = &jac[i * n..(i + 1) * n];
            for &j in self.blk.iter().chain(&self.border) {
                self.q_rows[at] = s * jrow[j];
                at += 1;
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place with the factors of [`Structured::factorise`].
    fn solve(&mut self, b: &mut [f64]) {
        let nb = self.border.len();
        // y_k = A_kk⁻¹ b_k, r_B = b_B − Σ A_Bk y_k.
        for (r, &i) in self.border.iter().enumerate() {
            self.tmp_b[r] = b[i];
        }
        for k in 0..self.blocks() {
            let (o0, o1) = (self.off[k], self.off[k + 1]);
            let sk = o1 - o0;
            let w = sk + nb;
            let m = &self.aug[self.aug_off[k]..self.aug_off[k + 1]];
            let y = &mut self.tmp[..sk];
            for (r, &i) in self.blk[o0..o1].iter().enumerate() {
                y[r] = b[i];
            }
            for (p, &q) in self.piv[o0..o1].iter().enumerate() {
                y.swap(p, q);
            }
            for r in 1..sk {
                let mut acc = y[r];
                for c in 0..r {
                    acc -= m[r * w + c] * y[c];
                }
                y[r] = acc;
            }
            for r in (0..sk).rev() {
                let mut acc = y[r];
                for c in r + 1..sk {
                    acc -= m[r * w + c] * y[c];
                }
                y[r] = acc / m[r * w + r];
            }
            for (r, &i) in self.blk[o0..o1].iter().enumerate() {
                b[i] = y[r];
            }
            let a_bk = &self.a_bk[o0 * nb..o1 * nb];
            for (rb, arow) in self.tmp_b.iter_mut().zip(a_bk.chunks_exact(sk)) {
                let dot: f64 = arow.iter().zip(y.iter()).map(|(a, y)| a * y).sum();
                *rb -= dot;
            }
        }
        // x_B = S⁻¹ r_B, x_k = y_k − X_k x_B.
        lu_solve(&self.schur, &self.schur_piv, nb, &mut self.tmp_b);
        for (r, &i) in self.border.iter().enumerate() {
            b[i] = self.tmp_b[r];
        }
        for k in 0..self.blocks() {
            let (o0, o1) = (self.off[k], self.off[k + 1]);
            let sk = o1 - o0;
            let w = sk + nb;
            let m = &self.aug[self.aug_off[k]..self.aug_off[k + 1]];
            for (r, &i) in self.blk[o0..o1].iter().enumerate() {
                let dot: f64 = m[r * w + sk..(r + 1) * w]
                    .iter()
                    .zip(&self.tmp_b)
                    .map(|(x, v)| x * v)
                    .sum();
                b[i] -= dot;
            }
        }
        // The quadrature unknowns by substitution.
        let mut at = 0;
        for k in 0..self.blocks() {
            let (o0, o1) = (self.off[k], self.off[k + 1]);
            for &i in &self.blk_q[self.off_q[k]..self.off_q[k + 1]] {
                let mut acc = 0.0;
                for &j in self.blk[o0..o1].iter().chain(&self.border) {
                    acc += self.q_rows[at] * b[j];
                    at += 1;
                }
                b[i] -= acc;
            }
        }
        for &i in &self.border_q {
            let mut acc = 0.0;
            for &j in self.blk.iter().chain(&self.border) {
                acc += self.q_rows[at] * b[j];
                at += 1;
            }
            b[i] -= acc;
        }
    }
}

/// Factors of `A = I + s J` for the implicit methods: the bordered block-diagonal elimination
/// where the system declares blocks ([`OdeSystem::jacobian_blocks`](super::OdeSystem::jacobian_blocks)),
/// the dense LU otherwise or when a block is singular. All storage is allocated by
/// [`ShiftedLu::new`] and [`ShiftedLu::set_structure`].
#[derive(Clone, Debug)]
pub(crate) struct ShiftedLu {
    n: usize,
    dense: Vec<f64>,
    piv: Vec<usize>,
    structured: Option<Structured>,
    /// Whether the last factorisation is the dense one.
    is_dense: bool,
}

impl ShiftedLu {
    /// Dense factors for `n` unknowns (the `n²` matrix allocated here).
    pub(crate) fn new(n: usize) -> ShiftedLu {
        ShiftedLu {
            n,
            dense: vec![0.0; n * n],
            piv: vec![0; n],
            structured: None,
            is_dense: true,
        }
    }

    /// Uses `blocks` (see the [module documentation](self)) with the columns that enter the
    /// right-hand side (`enters[j]`); invalid blocks (an index out of range or in two blocks)
    /// leave the dense factorisation.
    pub(crate) fn set_structure(&mut self, blocks: Option<&[Vec<usize>]>, enters: &[bool]) {
        self.structured = blocks.and_then(|b| Structured::new(self.n, b, enters));
    }

    /// Whether the structure is in use.
    #[cfg(test)]
    pub(crate) fn is_structured(&self) -> bool {
        self.structured.is_some()
    }

    /// Factorises `I + s J` (`jac` row-major `n × n`). Returns the index of a zero or
    /// non-finite pivot of the dense factorisation.
    pub(crate) fn factorise(&mut self, jac: &[f64], s: f64) -> Result<(), usize> {
        let n = self.n;
        if let Some(st) = self.structured.as_mut() {
            if st.factorise(jac, n, s).is_ok() {
                self.is_dense = false;
                return Ok(());
            }
        }
        self.is_dense = true;
        for (l, j) in self.dense.iter_mut().zip(jac) {
            *l = s * j;
        }
        for i in 0..n {
            self.dense[i * n + i] += 1.0;
        }
        lu_factorise(&mut self.dense, &mut self.piv, n)
    }

    /// Solves `(I + s J) x = b` in place with the last factors.
    pub(crate) fn solve(&mut self, b: &mut [f64]) {
        match (self.is_dense, self.structured.as_mut()) {
            (false, Some(st)) => st.solve(b),
            _ => lu_solve(&self.dense, &self.piv, self.n, b),
        }
    }
}

/// How an implicit method gets `J = ∂f/∂y` (and `f_t = ∂f/∂t`): the system's own Jacobian
/// ([`OdeSystem::jacobian`]) where it has one, else forward differences, one evaluation per
/// column that enters `f` ([`OdeSystem::enters_rhs`]); `f_t` by a forward difference unless the
/// system is autonomous ([`OdeSystem::is_autonomous`]). The one home of this for
/// [`super::Rosenbrock`] and [`super::Rodas`]; its scratch is allocated by [`JacobianSource::new`].
#[derive(Clone, Debug)]
pub(crate) struct JacobianSource {
    /// Which columns of the Jacobian are evaluated.
    columns: Vec<bool>,
    /// Whether `columns` and `autonomous` were read from the system.
    known: bool,
    autonomous: bool,
    /// Whether the system's own Jacobian is used when it has one.
    pub(crate) use_system: bool,
    /// Jacobians evaluated (by the system or by differences).
    pub(crate) evaluations: u64,
    y_pert: Vec<f64>,
    f_pert: Vec<f64>,
}

impl JacobianSource {
    /// For systems of dimension `n`.
    pub(crate) fn new(n: usize) -> JacobianSource {
        JacobianSource {
            columns: vec![true; n],
            known: false,
            autonomous: false,
            use_system: true,
            evaluations: 0,
            y_pert: vec![0.0; n],
            f_pert: vec![0.0; n],
        }
    }

    /// Reads the system's columns, autonomy and block structure once (at the first step),
    /// giving the structure to `lu`.
    pub(crate) fn learn<S: OdeSystem + ?Sized>(&mut self, sys: &S, lu: &mut ShiftedLu) {
        if self.known {
            return;
        }
        for (j, c) in self.columns.iter_mut().enumerate() {
            *c = sys.enters_rhs(j);
        }
        self.autonomous = sys.is_autonomous();
        lu.set_structure(sys.jacobian_blocks().as_deref(), &self.columns);
        self.known = true;
    }

    /// `jac = ∂f/∂y` and `ft = ∂f/∂t` (zero-filled when autonomous) at `(t, y)` with `f0 = f(t,
    /// y)`, counting the evaluations of `f` in `stats`. Returns the first non-finite component
    /// (of a perturbed derivative, or the row of a non-finite entry of the system's Jacobian).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        f0: &[f64],
        jac: &mut [f64],
        ft: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), usize> {
        let n = y.len();
        self.evaluations += 1;
        let own = if self.use_system {
            sys.jacobian(t, y, jac)
        } else {
            None
        };
        match own {
            Some(false) => {
                let bad = jac.iter().position(|x| !x.is_finite());
                return Err(bad.map_or(0, |k| k / n));
            }
            Some(true) => {}
            None => {
                jac.fill(0.0);
                self.y_pert.copy_from_slice(y);
                for j in 0..n {
                    if !self.columns[j] {
                        continue;
                    }
                    // Hairer & Wanner's RADAU5 increment: sqrt(eps * max(1e-5, |y_j|)).
                    let delta = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
                    self.y_pert[j] = y[j] + delta;
                    let delta = self.y_pert[j] - y[j];
                    sys.rhs(t, &self.y_pert, &mut self.f_pert);
                    stats.rhs_evaluations += 1;
                    self.y_pert[j] = y[j];
                    if let Some(i) = first_non_finite(&self.f_pert) {
                        return Err(i);
                    }
                    for i in 0..n {
                        jac[i * n + j] = (self.f_pert[i] - f0[i]) / delta;
                    }
                }
            }
        }
        if self.autonomous {
            ft.fill(0.0);
        } else {
            let dt = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
            let dt = (t + dt) - t;
            sys.rhs(t + dt, y, &mut self.f_pert);
            stats.rhs_evaluations += 1;
            if let Some(i) = first_non_finite(&self.f_pert) {
                return Err(i);
            }
            for ((d, f), f0) in ft.iter_mut().zip(&self.f_pert).zip(f0) {
                *d = (f - f0) / dt;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random number in `[-1, 1)` (a fixed LCG: reproducible without dependencies).
    fn rand(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// A bordered block-diagonal `J` over `n` unknowns with `blocks`, zero columns at `!enters`.
    fn structured_jacobian(
        n: usize,
        blocks: &[Vec<usize>],
        enters: &[bool],
        seed: u64,
    ) -> Vec<f64> {
        let mut owner = vec![None; n];
        for (k, b) in blocks.iter().enumerate() {
            for &i in b {
                owner[i] = Some(k);
            }
        }
        let mut st = seed;
        let mut jac = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let couples = match (owner[i], owner[j]) {
                    (Some(a), Some(b)) => a == b,
                    _ => true,
                };
                if couples && enters[j] {
                    jac[i * n + j] = 3.0 * rand(&mut st);
                }
            }
        }
        jac
    }

    fn residual(jac: &[f64], n: usize, s: f64, x: &[f64], b: &[f64]) -> f64 {
        (0..n)
            .map(|i| {
                let ax: f64 = (0..n)
                    .map(|j| (s * jac[i * n + j] + if i == j { 1.0 } else { 0.0 }) * x[j])
                    .sum();
                (ax - b[i]).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_structured_solve_agrees_with_the_dense_one() {
        // Interleaved blocks, a border in between, quadrature entries in blocks and the border.
        let n = 23;
        let blocks = vec![
            vec![1, 5, 9, 13, 17],
            vec![2, 6, 10, 14, 18],
            vec![3, 7, 11, 15, 19],
        ];
        let mut enters = vec![true; n];
        for i in [13, 14, 15, 21, 22] {
            enters[i] = false;
        }
        for (seed, s) in [(1, -0.01), (2, -0.5), (3, -7.0)] {
            let jac = structured_jacobian(n, &blocks, &enters, seed);
            let mut st = ShiftedLu::new(n);
            st.set_structure(Some(&blocks), &enters);
            assert!(st.is_structured());
            st.factorise(&jac, s).unwrap();
            assert!(!st.is_dense, "the structured factorisation is used");
            let mut dense = ShiftedLu::new(n);
            dense.factorise(&jac, s).unwrap();
            let mut r = seed * 77;
            let b: Vec<f64> = (0..n).map(|_| rand(&mut r)).collect();
            let (mut x1, mut x2) = (b.clone(), b.clone());
            st.solve(&mut x1);
            dense.solve(&mut x2);
            let scale = x2.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            for (a, c) in x1.iter().zip(&x2) {
                assert!((a - c).abs() <= 1e-11 * scale, "{a} vs {c} (s = {s})");
            }
            assert!(residual(&jac, n, s, &x1, &b) < 1e-10 * scale);
        }
    }

    #[test]
    fn a_singular_block_falls_back_to_the_dense_factorisation() {
        // A = I − J = [[0, 0, 1], [0, 1, 0], [1, 0, 0]]: its block {0, 1} is singular, A is not.
        let n = 3;
        let s = -1.0;
        #[rustfmt::skip]
        let jac = vec![
            1.0, 0.0, -1.0,
            0.0, 0.0, 0.0,
            -1.0, 0.0, 1.0,
        ];
        let blocks = vec![vec![0, 1]];
        let enters = vec![true; n];
        let mut st = ShiftedLu::new(n);
        st.set_structure(Some(&blocks), &enters);
        st.factorise(&jac, s).unwrap();
        assert!(st.is_dense);
        let b = vec![1.0, 2.0, 3.0];
        let mut x = b.clone();
        st.solve(&mut x);
        assert!(residual(&jac, n, s, &x, &b) < 1e-12);
    }

    #[test]
    fn invalid_blocks_leave_the_dense_factorisation() {
        let enters = vec![true; 4];
        for blocks in [vec![vec![0, 4]], vec![vec![0, 1], vec![1, 2]], vec![]] {
            let mut st = ShiftedLu::new(4);
            st.set_structure(Some(&blocks), &enters);
            assert!(!st.is_structured(), "{blocks:?}");
        }
    }

    #[test]
    fn lu_solves_a_system_that_needs_pivoting() {
        let n = 3;
        let a0 = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a0[i * n + j] * x[j]).sum())
            .collect();
        let mut a = a0.to_vec();
        let mut piv = vec![0; n];
        lu_factorise(&mut a, &mut piv, n).unwrap();
        lu_solve(&a, &piv, n, &mut b);
        for (bi, xi) in b.iter().zip(x) {
            assert!((bi - xi).abs() < 1e-14, "{b:?}");
        }
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        assert_eq!(lu_factorise(&mut singular, &mut piv[..2], 2), Err(1));
    }
}
