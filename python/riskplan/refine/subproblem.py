"""The paper's convex subproblem (eqs. 7-8), assembled directly as Clarabel's
native data: min 1/2 z'Pz + q'z  s.t.  A z + s = b, s in {0}^{n_eq} x R_+^{n_in}.

Decision vector z (in this order):
    x (K+1, 5) | u (K, 2) | var (K) | cvar_slack (K, M) | defect_plus (K, 5) | defect_minus (K, 5)
    | term_plus (5) | term_minus (5) | sdf_slack (K+1)

(The paper's symbols for them: ``var`` is its VaR level tau_k of each edge's
CVaR epigraph, ``cvar_slack`` the epigraph slacks eta_{k,m}, ``defect_plus``,
``defect_minus`` the split virtual controls nu+, nu-, ``term_plus``,
``term_minus`` the terminal slacks sigma_T+, sigma_T-, ``sdf_slack`` the l1
buffers sigma_k of the SDF rows; below, only the names. In the layout
(:class:`Layout`) they are the offsets ``var``, ``cvar_slack``, ``nup``,
``num``, ``tp``, ``tm`` and ``sdf_slack``. The trust region's scale is
``trust_scale``.)

When alpha M <= 1 the epigraph's minimum over var_k is at var_k = max_m of the
linearised risks, with every cvar_slack = 0: CVaR of M equally likely samples
at a tail of at most one sample is their maximum. The slacks are then left out
(``Layout.cvar_slacks`` False): the same solutions and objective from K M fewer
variables and rows (the CVaR rows read g^s x_k + g^u u_k - var_k <= -Rtilde_{k,m}),
and a 13% faster solve on the paper scenario (benchmarks/README.md).

Equalities: x_0 = x_start; x_K - term_plus + term_minus = x_goal;
            x_{k+1} - A_k x_k - B_k u_k - defect_plus_k + defect_minus_k = d_k,
            d_k = f_k - A_k xbar_k - B_k ubar_k.
Inequalities (A z <= b):
    g^s x_k + g^u u_k - var_k - cvar_slack_{k,m} <= -Rtilde_{k,m},  Rtilde = R - g^s xbar_k - g^u ubar_k
    -cvar_slack <= 0;  -grad_k p_k - sdf_slack_k <= -(d_safe - hbar_k + grad_k pbar_k);  -slacks <= 0
    u_min <= u_k <= u_max;  r <= x_k, y_k <= (width, height) - r;
    |x - xbar| <= trust_scale Dx, |u - ubar| <= trust_scale Du.

Each variable's bound box and trust box are one pair of rows holding their
intersection (the same feasible set with 8K + 4 fewer rows).

With ``RefineOptions.step.curvature`` other than "none", P also holds a 7x7 block over
each edge's (x_k, u_k) for the curvature term 1/2 (z_k - zbar_k)' H_k (z_k - zbar_k)
(``set_curvature``; riskplan.refine.curvature), and q and the objective's
constant change with zbar; the paper's subproblem is the default, without it.

The sparsity pattern (row, column of every entry) is built once per problem
size; each iteration only fills the values, so P, A keep one CSC structure,
and one Clarabel solver is updated in place (no new symbolic factorisation).
Clarabel's tolerance (``RefineOptions.solver.tolerance``) and iterative refinement
(``RefineOptions.solver.refinement``, off; a failed solve is repeated with it on)
were chosen by measurement, see benchmarks/README.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
from scipy import sparse

from riskplan.planning.control import effort_coefficients

SOLVED = ("Solved", "AlmostSolved")  # Clarabel statuses whose solution the SCP uses


@dataclass(frozen=True)
class SubproblemSolution:
    status: str            # Clarabel's status, e.g. "Solved"
    solved: bool           # Solved or AlmostSolved
    x: np.ndarray          # (K+1, 5)
    u: np.ndarray          # (K, 2)
    var: np.ndarray        # (K,) the VaR level of each edge's CVaR epigraph
    cvar_slack: np.ndarray  # (K, M) the epigraph slacks (zeros when alpha M <= 1, see the module docstring)
    nu: np.ndarray         # (K, 5) defect_plus - defect_minus, the net virtual control
    objective: float       # 1/2 z'Pz + q'z at the solution (the linearised penalised cost L)
    z: np.ndarray
    solve_time_s: float
    setup_time_s: float
    iterations: int
    dual: np.ndarray | None = None  # Clarabel's dual of every row (P z + q + A' dual = 0); see row_duals


class Layout:
    """Variable and row offsets for sizes K (edges), M (disturbances); ``cvar_slacks`` False leaves out the
    epigraph slacks (exact when alpha M <= 1, see the module docstring)."""

    def __init__(self, K: int, M: int, cvar_slacks: bool = True):
        self.K, self.M = K, M
        self.cvar_slacks = bool(cvar_slacks)
        o = 0
        self.x = o; o += 5 * (K + 1)
        self.u = o; o += 2 * K
        self.var = o; o += K
        self.cvar_slack = o; o += K * M if cvar_slacks else 0
        self.nup = o; o += 5 * K
        self.num = o; o += 5 * K
        self.tp = o; o += 5
        self.tm = o; o += 5
        self.sdf_slack = o; o += K + 1
        self.n = o

    def xi(self, k, i):
        return self.x + 5 * k + i

    def ui(self, k, j):
        return self.u + 2 * k + j


class _Rows:
    """Sparse entries (R, C, V) of the constraint matrix, added row by row; ``row`` is the next free row."""

    def __init__(self):
        self.R, self.C, self.V = [], [], []
        self.row = 0

    def add(self, r: int, c: int, v: float) -> None:
        self.R.append(r)
        self.C.append(c)
        self.V.append(v)

    def box(self, index, outer: int, inner: int) -> int:
        """Rows +v <= hi, -v <= -lo for v = index(a, b), a < outer, b < inner; returns the first row."""
        first = self.row
        for a in range(outer):
            for b in range(inner):
                self.add(self.row, index(a, b), 1.0)
                self.add(self.row + 1, index(a, b), -1.0)
                self.row += 2
        return first


class ConvexSubproblem:
    """Builds and solves the subproblem for fixed K, M, edge durations and scenario bounds."""

    def __init__(self, K: int, M: int, durations, workspace, robot_radius: float, u_min, u_max, options):
        self.L = Layout(K, M, cvar_slacks=options.objective.alpha * M > 1)
        self.options = options
        self.K, self.M = K, M
        self.u_min, self.u_max = np.asarray(u_min, float), np.asarray(u_max, float)
        self.pos_lo = np.full(2, robot_radius)
        self.pos_hi = np.asarray(workspace, float) - robot_radius
        self.P, self.q = self._objective(np.asarray(durations, float))
        self.q_paper = self.q
        self.constant = 0.0  # objective constant of the curvature term (set_curvature)
        rows = _Rows()
        self._static_rows(rows)
        self.m = rows.row
        self.n_static = len(rows.V)
        self._dynamic_pattern(rows)
        self._csc_pattern(rows)
        self.cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(self.m - self.n_eq)]
        self.settings = self._solver_settings()
        self._solver = None
        self.refinement_retries = 0  # subproblems solved again with iterative refinement (see solve)
        self.P_triu = sparse.triu(self.P).tocsc()
        if options.step.curvature != "none":
            self._curvature_pattern()
        self.P_full = (self.P_triu + sparse.triu(self.P_triu, k=1).T).tocsc()

    def _objective(self, dt):
        """P (upper triangle, CSC) and q, constant across iterations."""
        K, M, L, o = self.K, self.M, self.L, self.options.objective
        Pd = {}
        effort = effort_coefficients(dt, self.options.control)  # the effort term is w_u sum(effort * u**2)
        for k in range(K):
            Pd[(L.ui(k, 0), L.ui(k, 0))] = 2 * o.w_u * effort[k, 0]
            Pd[(L.ui(k, 1), L.ui(k, 1))] = 2 * o.w_u * effort[k, 1]
        for k in range(K):  # arc length: w_arc ||p_{k+1} - p_k||^2
            for i in range(2):
                a, b = L.xi(k, i), L.xi(k + 1, i)
                Pd[(a, a)] = Pd.get((a, a), 0.0) + 2 * o.w_arc
                Pd[(b, b)] = Pd.get((b, b), 0.0) + 2 * o.w_arc
                Pd[(a, b)] = Pd.get((a, b), 0.0) - 2 * o.w_arc
        r, c = zip(*Pd.keys())
        P = sparse.csc_matrix((list(Pd.values()), (r, c)), shape=(L.n, L.n))
        q = np.zeros(L.n)
        q[L.var:L.var + K] = o.w_risk
        if L.cvar_slacks:
            q[L.cvar_slack:L.cvar_slack + K * M] = o.w_risk / (o.alpha * M)
        q[L.nup:L.num + 5 * K] = o.w_nu
        q[L.tp:L.tm + 5] = o.w_term
        q[L.sdf_slack:L.sdf_slack + K + 1] = o.w_sdf
        return P, q

    def block_indices(self) -> np.ndarray:
        """(K, 7) positions in z of each edge's (x_k (5), u_k (2)), increasing along a row."""
        L, K = self.L, self.K
        return np.column_stack([L.x + 5 * np.arange(K)[:, None] + np.arange(5), L.u + 2 * np.arange(K)[:, None]
                                + np.arange(2)])

    def _curvature_pattern(self) -> None:
        """P's structure holding the paper's entries and the upper triangle of every edge's 7x7 curvature
        block (RefineOptions.step.curvature), with a map from (paper entries, block entries) to P's values."""
        n = self.L.n
        base = self.P_triu.tocoo()
        idx = self.block_indices()
        a, b = np.triu_indices(7)
        self._block_ab = (a, b)
        rows = np.concatenate([base.row, idx[:, a].ravel()])
        cols = np.concatenate([base.col, idx[:, b].ravel()])
        keys, self._P_slot = np.unique(cols.astype(np.int64) * n + rows, return_inverse=True)  # CSC order
        self._P_base = base.data
        self._P_rows, self._P_indptr = keys % n, np.concatenate([[0], np.cumsum(np.bincount(keys // n, minlength=n))])
        self.P_triu = self._P_matrix(np.zeros((self.K, 7, 7)))

    def _P_matrix(self, H):
        """The paper's P plus the blocks H (K, 7, 7), upper triangle, in the curvature pattern."""
        a, b = self._block_ab
        values = np.concatenate([self._P_base, H[:, a, b].ravel()])
        data = np.bincount(self._P_slot, weights=values, minlength=len(self._P_rows))
        return sparse.csc_matrix((data, self._P_rows, self._P_indptr), shape=(self.L.n, self.L.n))

    def set_curvature(self, H, xbar, ubar) -> None:
        """Add sum_k 1/2 (z_k - zbar_k)' H_k (z_k - zbar_k) to the objective of the next solves; H (K, 7, 7)
        symmetric PSD over (x_k, u_k) (riskplan.refine.curvature). Needs RefineOptions.step.curvature != "none"."""
        if self.options.step.curvature == "none":
            raise ValueError("set_curvature needs RefineOptions.step.curvature 'bfgs', got 'none'")
        H = np.asarray(H, float)
        if H.shape != (self.K, 7, 7):
            raise ValueError(f"set_curvature: expected H ({self.K}, 7, 7), got {H.shape}")
        zbar = np.concatenate([np.asarray(xbar, float)[:-1], np.asarray(ubar, float)], axis=1)  # (K, 7)
        Hz = np.einsum("kij,kj->ki", H, zbar)
        self.q = self.q_paper.copy()
        self.q[self.block_indices()] -= Hz
        self.constant = 0.5 * float(np.sum(zbar * Hz))
        self.P_triu = self._P_matrix(H)
        self.P_full = (self.P_triu + sparse.triu(self.P_triu, k=1).T).tocsc()

    def row_duals(self, dual):
        """(y (K, 5), mu (K, M), lam (K+1,)): the duals of the dynamics, CVaR and SDF rows."""
        K, M = self.K, self.M
        dual = np.asarray(dual, float)
        return (dual[self.r_dyn:self.r_dyn + 5 * K].reshape(K, 5), dual[self.r_cvar:self.r_cvar + K * M].reshape(K, M),
                dual[self.r_sdf:self.r_sdf + K + 1])

    def _static_rows(self, rows: "_Rows") -> None:
        """The constant entries, row by row; records each block's first row (r_start, r_goal, ...)."""
        K, M, L = self.K, self.M, self.L
        add = rows.add
        self.r_start = rows.row
        for i in range(5):
            add(rows.row + i, L.xi(0, i), 1.0)
        rows.row += 5
        self.r_goal = rows.row
        for i in range(5):
            add(rows.row + i, L.xi(K, i), 1.0)
            add(rows.row + i, L.tp + i, -1.0)
            add(rows.row + i, L.tm + i, 1.0)
        rows.row += 5
        self.r_dyn = rows.row
        for k in range(K):
            for i in range(5):
                add(rows.row, L.xi(k + 1, i), 1.0)
                add(rows.row, L.nup + 5 * k + i, -1.0)
                add(rows.row, L.num + 5 * k + i, 1.0)
                rows.row += 1
        self.n_eq = rows.row
        self.r_cvar = rows.row  # CVaR epigraph rows (static part: -var, -cvar_slack)
        for k in range(K):
            for m in range(M):
                add(rows.row, L.var + k, -1.0)
                if L.cvar_slacks:
                    add(rows.row, L.cvar_slack + k * M + m, -1.0)
                rows.row += 1
        self.r_sdf = rows.row  # SDF rows (static: -sdf_slack)
        for k in range(K + 1):
            add(rows.row, L.sdf_slack + k, -1.0)
            rows.row += 1
        self.r_slack = rows.row  # slack nonnegativity: cvar_slack, defect_plus, defect_minus, term_plus, term_minus, sdf_slack
        for start, count in ((L.cvar_slack, K * M if L.cvar_slacks else 0), (L.nup, 5 * K), (L.num, 5 * K), (L.tp, 5), (L.tm, 5),
                             (L.sdf_slack, K + 1)):
            for j in range(count):
                add(rows.row, start + j, -1.0)
                rows.row += 1
        self.r_trust_x = rows.box(L.xi, K + 1, 5)  # trust region, intersected with the workspace on x, y
        self.r_trust_u = rows.box(L.ui, K, 2)      # trust region, intersected with the control bounds

    def _dynamic_pattern(self, rows: "_Rows") -> None:
        """Positions of the per-iteration blocks: -A_k, -B_k in the dynamics rows; g^s, g^u in the CVaR rows;
        -grad in the SDF rows (values filled by ``assemble`` in this order)."""
        K, M, L = self.K, self.M, self.L
        R, C = rows.R, rows.C
        kk, ii, jj = np.meshgrid(np.arange(K), np.arange(5), np.arange(5), indexing="ij")
        R += list((self.r_dyn + 5 * kk + ii).ravel()); C += list((L.x + 5 * kk + jj).ravel())
        kk, ii, jj = np.meshgrid(np.arange(K), np.arange(5), np.arange(2), indexing="ij")
        R += list((self.r_dyn + 5 * kk + ii).ravel()); C += list((L.u + 2 * kk + jj).ravel())
        kk, mm, jj = np.meshgrid(np.arange(K), np.arange(M), np.arange(5), indexing="ij")
        R += list((self.r_cvar + M * kk + mm).ravel()); C += list((L.x + 5 * kk + jj).ravel())
        kk, mm, jj = np.meshgrid(np.arange(K), np.arange(M), np.arange(2), indexing="ij")
        R += list((self.r_cvar + M * kk + mm).ravel()); C += list((L.u + 2 * kk + jj).ravel())
        kk, jj = np.meshgrid(np.arange(K + 1), np.arange(2), indexing="ij")
        R += list((self.r_sdf + kk).ravel()); C += list((L.x + 5 * kk + jj).ravel())

    def _csc_pattern(self, rows: "_Rows") -> None:
        """One CSC structure for every iteration: entry order, row indices, column pointers."""
        r = np.asarray(rows.R, dtype=np.int64)
        c = np.asarray(rows.C, dtype=np.int64)
        self.static_values = np.asarray(rows.V, dtype=float)
        self.order = np.lexsort((r, c))  # CSC order: by column, then row
        self.indices = r[self.order]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=self.L.n))])

    def _solver_settings(self):
        o = self.options.solver
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.direct_solve_method = o.method
        settings.presolve_enable = False  # keeps the row set fixed, so the solver can be updated in place
        for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            setattr(settings, name, o.tolerance)
        settings.tol_ktratio = 10 * o.tolerance
        settings.iterative_refinement_enable = bool(o.refinement)
        return settings

    # ------------------------------------------------------------------
    def assemble(self, lin, xbar, ubar, x_start, x_goal, trust_scale: float):
        """(A (CSC), b) for linearisation `lin` at (xbar, ubar), trust scale trust_scale."""
        K, M, L, o = self.K, self.M, self.L, self.options
        data = np.concatenate([self.static_values, (-lin.A).ravel(), (-lin.B).ravel(), lin.gs.ravel(), lin.gu.ravel(),
                               (-lin.dh).ravel()])
        A = sparse.csc_matrix((data[self.order], self.indices, self.indptr), shape=(self.m, L.n))
        b = np.zeros(self.m)
        b[self.r_start:self.r_start + 5] = x_start
        b[self.r_goal:self.r_goal + 5] = x_goal
        d = lin.f - np.einsum("kij,kj->ki", lin.A, xbar[:-1]) - np.einsum("kij,kj->ki", lin.B, ubar)
        b[self.r_dyn:self.r_dyn + 5 * K] = d.ravel()
        Rt = lin.R - np.einsum("kmj,kj->km", lin.gs, xbar[:-1]) - np.einsum("kmj,kj->km", lin.gu, ubar)
        b[self.r_cvar:self.r_cvar + K * M] = -Rt.ravel()
        pbar = xbar[:, :2]
        b[self.r_sdf:self.r_sdf + K + 1] = -(o.objective.d_safe - lin.h + np.sum(lin.dh * pbar, axis=1))
        # slacks: b = 0 already
        dx = trust_scale * np.asarray(o.trust.radius_x)
        tx = np.empty((K + 1, 5, 2))
        tx[:, :, 0] = xbar + dx
        tx[:, :, 1] = -(xbar - dx)
        tx[:, :2, 0] = np.minimum(tx[:, :2, 0], self.pos_hi)
        tx[:, :2, 1] = np.minimum(tx[:, :2, 1], -self.pos_lo)
        b[self.r_trust_x:self.r_trust_x + 10 * (K + 1)] = tx.ravel()
        du = trust_scale * np.asarray(o.trust.radius_u)
        tu = np.empty((K, 2, 2))
        tu[:, :, 0] = np.minimum(ubar + du, self.u_max)
        tu[:, :, 1] = np.minimum(-(ubar - du), -self.u_min)
        b[self.r_trust_u:self.r_trust_u + 4 * K] = tu.ravel()
        return A, b

    def objective(self, z) -> float:
        """1/2 z'Pz + q'z (+ the curvature term's constant, see set_curvature)."""
        return float(0.5 * z @ (self.P_full @ z) + self.q @ z + self.constant)

    def solve(self, A, b) -> SubproblemSolution:
        K, M, L = self.K, self.M, self.L
        t0 = time.perf_counter()
        if self._solver is None:
            self._solver = clarabel.DefaultSolver(self.P_triu, self.q, A, b, self.cones, self.settings)
        elif self.options.step.curvature != "none":  # same sparsity, new values: Clarabel refactors numerically only
            self._solver.update(P=self.P_triu.data, q=self.q, A=A.data, b=b)
        else:
            self._solver.update(A=A.data, b=b)
        t1 = time.perf_counter()
        sol = self._solver.solve()
        status = str(sol.status)
        if status not in SOLVED and not self.settings.iterative_refinement_enable:
            # the cheap settings failed on this one: solve it again with iterative refinement
            settings = self._solver_settings()
            settings.iterative_refinement_enable = True
            sol = clarabel.DefaultSolver(self.P_triu, self.q, A, b, self.cones, settings).solve()
            status = str(sol.status)
            self.refinement_retries += 1
        t2 = time.perf_counter()
        z = np.asarray(sol.x)
        solved = status in SOLVED
        obj = self.objective(z) if solved else float("nan")
        return SubproblemSolution(
            status=status, solved=solved,
            x=z[L.x:L.u].reshape(K + 1, 5), u=z[L.u:L.var].reshape(K, 2), var=z[L.var:L.cvar_slack],
            cvar_slack=z[L.cvar_slack:L.nup].reshape(K, M) if L.cvar_slacks else np.zeros((K, M)), nu=(z[L.nup:L.num] - z[L.num:L.tp]).reshape(K, 5),
            objective=obj, z=z, solve_time_s=t2 - t1, setup_time_s=t1 - t0, iterations=int(sol.iterations),
            dual=np.asarray(sol.z),
        )
