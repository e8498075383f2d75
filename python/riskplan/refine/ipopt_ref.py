"""The reference: the same nonlinear problem, before convexification, solved
by Debian's Ipopt through cyipopt from the same initial guess.

Variables (the layout of riskplan.refine.subproblem less the virtual controls):
x (K+1, 5), u (K, 2), var (K), cvar_slack (K, M) >= 0, term_plus, term_minus (5) >= 0,
sdf_slack (K+1) >= 0. Objective: the paper's eq. (7) without the virtual
controls. Constraints: x_0 = x_start; x_{k+1} = f_edge(x_k, u_k) (hard);
x_K - term_plus + term_minus = x_goal; cvar_slack_{k,m} + var_k - R_{k,m}(x_k, u_k) >= 0;
h(p_k) - d_safe + sdf_slack_k >= 0; control and workspace bounds as bounds.
First derivatives are JAX's exact Jacobians (the same functions SCP uses);
the Hessian of the Lagrangian is exact too: per edge a 7x7 block over
(x_k, u_k) from JAX (forward-over-reverse, ``EdgeFunctions.hessian_blocks``)
for the dynamics and risk rows, the SDF's 2x2 Hessian at each knot, and the
constant effort and arc-length terms. Ipopt runs to its own convergence.
"""

from __future__ import annotations

import time

import numpy as np

from riskplan.dynamics import ConformalSet, RoverModelFile
from riskplan.planning.control import effort_coefficients
from riskplan.refine.options import RefineOptions
from riskplan.refine.scp import RefineProblem, RefineResult, finish, setup
from riskplan.refine.subproblem import Layout


class _Nlp:
    def __init__(self, prob: RefineProblem, goal, x_start):
        self.p, self.goal, self.x_start = prob, goal, x_start
        K, M = prob.K, prob.M
        self.L = Layout(K, M)  # same layout; defect_plus / defect_minus are fixed at zero by their bounds
        self._at, self._lin = None, None
        self.iterations = 0
        o = prob.options.objective
        L = self.L
        self.q = np.zeros(L.n)
        self.q[L.var:L.var + K] = o.w_risk
        self.q[L.cvar_slack:L.cvar_slack + K * M] = o.w_risk / (o.alpha * M)
        self.q[L.tp:L.tm + 5] = o.w_term
        self.q[L.sdf_slack:L.sdf_slack + K + 1] = o.w_sdf
        self.Rw = o.w_u * effort_coefficients(prob.durations, prob.options.control)  # (K, 2): the effort term is sum(Rw * u**2)
        # constraint rows: start (5) | dynamics (5K) | goal (5) | cvar (KM) | sdf (K+1)
        rows, cols = [], []
        r = 0
        for i in range(5):
            rows.append(r + i); cols.append(L.xi(0, i))
        r += 5
        self.r_dyn = r
        for k in range(K):
            for i in range(5):
                rows.append(r + 5 * k + i); cols.append(L.xi(k + 1, i))
                for j in range(5):
                    rows.append(r + 5 * k + i); cols.append(L.xi(k, j))
                for j in range(2):
                    rows.append(r + 5 * k + i); cols.append(L.ui(k, j))
        r += 5 * K
        self.r_goal = r
        for i in range(5):
            rows += [r + i] * 3
            cols += [L.xi(K, i), L.tp + i, L.tm + i]
        r += 5
        self.r_cvar = r
        for k in range(K):
            for m in range(M):
                rr = r + M * k + m
                rows += [rr, rr]
                cols += [L.cvar_slack + M * k + m, L.var + k]
                rows += [rr] * 7
                cols += [L.xi(k, j) for j in range(5)] + [L.ui(k, j) for j in range(2)]
        r += K * M
        self.r_sdf = r
        for k in range(K + 1):
            rows += [r + k] * 3
            cols += [L.sdf_slack + k, L.xi(k, 0), L.xi(k, 1)]
        r += K + 1
        self.m = r
        self.rows, self.cols = np.array(rows), np.array(cols)
        self._hessian_pattern()

    def _hessian_pattern(self):
        """Lower-triangle entries of the Lagrangian's Hessian: each edge's (x_k, u_k) block, the SDF blocks on
        the positions, and the arc-length couplings p_k -- p_{k+1}. ``_slot[name]`` maps each contribution
        to its entry."""
        L, K = self.L, self.p.K
        entries: dict = {}

        def slot(r, c):
            r, c = max(r, c), min(r, c)
            return entries.setdefault((r, c), len(entries))

        edge_vars = [[L.xi(k, i) for i in range(5)] + [L.ui(k, j) for j in range(2)] for k in range(K)]
        self._edge_slots = np.array([[[slot(a, b) for b in v] for a in v] for v in edge_vars])  # (K, 7, 7)
        pos = [[L.xi(k, 0), L.xi(k, 1)] for k in range(K + 1)]
        self._sdf_slots = np.array([[[slot(a, b) for b in v] for a in v] for v in pos])  # (K+1, 2, 2)
        self._arc_diag = np.array([[slot(v[i], v[i]) for i in range(2)] for v in pos])  # (K+1, 2)
        self._arc_off = np.array([[slot(pos[k][i], pos[k + 1][i]) for i in range(2)] for k in range(K)])
        self._effort_slots = np.array([[slot(L.ui(k, j), L.ui(k, j)) for j in range(2)] for k in range(K)])
        keys = list(entries)
        self.hrows = np.array([r for r, _ in keys])
        self.hcols = np.array([c for _, c in keys])

    def intermediate(self, alg_mod, iter_count, *args):
        self.iterations = int(iter_count)
        return True

    def hessianstructure(self):
        return self.hrows, self.hcols

    def hessian(self, z, lagrange, obj_factor):
        """obj_factor * Hess(objective) + sum_i lambda_i Hess(c_i), lower triangle in ``hessianstructure`` order."""
        K, M, o = self.p.K, self.p.M, self.p.options.objective
        x, u = self.split(z)
        lam = np.asarray(lagrange)
        lam_f = -lam[self.r_dyn:self.r_goal].reshape(K, 5)           # c_dyn = x_{k+1} - f(x_k, u_k)
        lam_R = -lam[self.r_cvar:self.r_sdf].reshape(K, M)           # c_cvar = eta + tau - R(x_k, u_k)
        lam_h = lam[self.r_sdf:]                                     # c_sdf = h(p_k) - d_safe + sdf_slack_k
        values = np.zeros(len(self.hrows))
        blocks = self.p.fns.hessian_blocks(x, u, self.p.n, self.p.disturbances, lam_f, lam_R)
        lower = np.tril(np.ones((7, 7), dtype=bool))
        np.add.at(values, self._edge_slots[:, lower], blocks[:, lower])
        lower2 = np.tril(np.ones((2, 2), dtype=bool))
        H_sdf = lam_h[:, None, None] * self.p.fns.sdf_hessian(x)
        np.add.at(values, self._sdf_slots[:, lower2], H_sdf[:, lower2])
        arc = 2 * o.w_arc * obj_factor
        counts = np.full(K + 1, 2.0)
        counts[[0, -1]] = 1.0  # end knots are in one segment
        np.add.at(values, self._arc_diag, arc * counts[:, None] * np.ones((K + 1, 2)))
        np.add.at(values, self._arc_off, -arc * np.ones((K, 2)))
        np.add.at(values, self._effort_slots, 2 * obj_factor * self.Rw)
        return values

    def split(self, z):
        L, K = self.L, self.p.K
        return z[L.x:L.u].reshape(K + 1, 5), z[L.u:L.var].reshape(K, 2)

    def lin(self, z):
        if self._at is None or not np.array_equal(self._at, z):
            x, u = self.split(z)
            self._lin = self.p.fns.linearize(x, u, self.p.n, self.p.disturbances)
            self._at = z.copy()
        return self._lin

    def objective(self, z):
        x, u = self.split(z)
        arc = np.sum(np.diff(x[:, :2], axis=0) ** 2)
        return float(np.sum(self.Rw * u ** 2) + self.q @ z + self.p.options.objective.w_arc * arc)

    def gradient(self, z):
        x, u = self.split(z)
        g = self.q.copy()
        L = self.L
        g[L.u:L.var] += (2 * self.Rw * u).ravel()
        dp = np.diff(x[:, :2], axis=0)
        ga = np.zeros((self.p.K + 1, 5))
        ga[1:, :2] += 2 * self.p.options.objective.w_arc * dp
        ga[:-1, :2] -= 2 * self.p.options.objective.w_arc * dp
        g[L.x:L.u] += ga.ravel()
        return g

    def constraints(self, z):
        L, K, M = self.L, self.p.K, self.p.M
        x, u = self.split(z)
        lin = self.lin(z)
        c = np.empty(self.m)
        c[0:5] = x[0] - self.x_start
        c[self.r_dyn:self.r_goal] = (x[1:] - lin.f).ravel()
        c[self.r_goal:self.r_cvar] = x[K] - z[L.tp:L.tp + 5] + z[L.tm:L.tm + 5] - self.goal
        cvar_slack = z[L.cvar_slack:L.nup].reshape(K, M)
        var = z[L.var:L.cvar_slack]
        c[self.r_cvar:self.r_sdf] = (cvar_slack + var[:, None] - lin.R).ravel()
        c[self.r_sdf:] = lin.h - self.p.options.objective.d_safe + z[L.sdf_slack:L.sdf_slack + K + 1]
        return c

    def jacobianstructure(self):
        return self.rows, self.cols

    def jacobian(self, z):
        K, M = self.p.K, self.p.M
        lin = self.lin(z)
        vals = [np.ones(5)]
        dyn = np.concatenate([np.ones((K, 5, 1)), -lin.A, -lin.B], axis=2)  # per row: x_{k+1}, x_k (5), u_k (2)
        vals.append(dyn.ravel())
        vals.append(np.tile([1.0, -1.0, 1.0], 5))
        cv = np.concatenate([np.ones((K, M, 2)), -lin.gs, -lin.gu], axis=2)
        vals.append(cv.ravel())
        sd = np.concatenate([np.ones((K + 1, 1)), lin.dh], axis=1)
        vals.append(sd.ravel())
        return np.concatenate(vals)


# Ipopt's ApplicationReturnStatus codes (IpReturnCodes_inc.h), the short names used in reports
_IPOPT_STATUS = {0: "Solve_Succeeded", 1: "Solved_To_Acceptable_Level", 2: "Infeasible_Problem_Detected",
                 3: "Search_Direction_Becomes_Too_Small", 4: "Diverging_Iterates", 5: "User_Requested_Stop",
                 6: "Feasible_Point_Found", -1: "Maximum_Iterations_Exceeded", -2: "Restoration_Failed",
                 -3: "Error_In_Step_Computation", -4: "Maximum_CpuTime_Exceeded", -10: "Not_Enough_Degrees_Of_Freedom",
                 -11: "Invalid_Problem_Definition", -13: "Invalid_Number_Detected", -100: "Unrecoverable_Exception",
                 -199: "Internal_Error"}


def refine_ipopt(scenario, states, controls, substeps, model: RoverModelFile | None = None,
                 conformal: ConformalSet | None = None, options: RefineOptions | None = None,
                 max_iter: int = 500, tol: float = 1e-7, *, problem=None, scoring=None) -> RefineResult:
    """Solve the nonlinear problem with Ipopt from the AO-RRT trajectory. ``problem`` and ``scoring`` as
    :func:`riskplan.refine.scp.refine_scp`'s."""
    import cyipopt

    t_start = time.perf_counter()
    prob, x0, u0 = setup(scenario, states, controls, substeps, model, conformal, options, problem, scoring)
    options = prob.options
    goal = prob.goal_for(x0[-1])
    x_start = np.array(scenario.start, dtype=float)
    nlp = _Nlp(prob, goal, x_start)
    L, K = nlp.L, prob.K
    lb, ub = np.full(L.n, -np.inf), np.full(L.n, np.inf)
    for k in range(K + 1):
        for i in range(2):
            lb[L.xi(k, i)] = prob.sub.pos_lo[i]
            ub[L.xi(k, i)] = prob.sub.pos_hi[i]
    for k in range(K):
        for j in range(2):
            lb[L.ui(k, j)], ub[L.ui(k, j)] = prob.u_min[j], prob.u_max[j]
    lb[L.cvar_slack:] = 0.0
    ub[L.nup:L.tp] = 0.0  # no virtual controls in the nonlinear problem
    z0 = np.zeros(L.n)
    z0[L.x:L.u] = x0.ravel()
    z0[L.u:L.var] = u0.ravel()
    lin0 = prob.fns.linearize(x0, u0, prob.n, prob.disturbances)
    z0[L.var:L.cvar_slack] = np.max(lin0.R, axis=1)
    d = x0[K] - goal
    z0[L.tp:L.tp + 5] = np.maximum(d, 0.0)
    z0[L.tm:L.tm + 5] = np.maximum(-d, 0.0)
    z0[L.sdf_slack:L.sdf_slack + K + 1] = np.maximum(0.0, options.objective.d_safe - lin0.h)
    cl = np.zeros(nlp.m)
    cu = np.zeros(nlp.m)
    cu[nlp.r_cvar:] = np.inf
    solver = cyipopt.Problem(n=L.n, m=nlp.m, problem_obj=nlp, lb=lb, ub=ub, cl=cl, cu=cu)
    solver.add_option("print_level", 0)
    solver.add_option("sb", "yes")
    solver.add_option("hessian_approximation", "exact")
    solver.add_option("max_iter", int(max_iter))
    solver.add_option("tol", float(tol))
    solver.add_option("constr_viol_tol", float(options.stop.defect_tol))
    solver.add_option("mu_strategy", "adaptive")
    z, info = solver.solve(z0)
    x, u = nlp.split(z)
    ok = info["status"] in (0, 1)  # solved, solved to acceptable level
    g = nlp.constraints(z)
    violation = max(float(np.max(np.abs(g[:nlp.r_cvar]))), float(np.max(np.maximum(0.0, -g[nlp.r_cvar:]), initial=0.0)))
    msg = info["status_msg"].decode() if isinstance(info["status_msg"], bytes) else str(info["status_msg"])
    if ok:
        status = "converged"
    elif info["status"] == -1 and violation <= options.stop.defect_tol:
        status = "feasible_max_iterations"  # feasible, not yet stationary to Ipopt's tolerance
    else:
        status = f"ipopt_{msg}"
    J, _ = prob.cost(x, u, goal)
    J0, _ = prob.cost(x0, u0, goal)
    totals = {"ipopt_iterations": nlp.iterations, "ipopt_status": _IPOPT_STATUS.get(info["status"], msg)}
    return finish(prob, x, u, status, J, J0, (), totals, t_start)
