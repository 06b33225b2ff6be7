"""Chain dynamics in reduced coordinates (docs/model.md §1.2, §1.3, §1.5).

Generalised coordinates q = (x_1, y_1, phi_1..phi_N): the centre of the head link and the link
angles; pin joints and rigid links hold by construction. The state is

    y = (q, qdot, l_c[muscles], W_muscle, W_fluid, W_damping)

the last three entries being energy quadratures (J) for the energy balance (muscle work in,
fluid dissipation and internal damping out).

Two classes:

* :class:`Chain` -- one parameter set: the body's constants, kinematics, energies, the joint
  terms for the case file, and single-state wrappers (``rhs``, ``jac``) for scipy and tests.
* :class:`ChainEnsemble` -- the dynamics, written once, for K cases of the same structure
  (same N, muscle model, moment form; any E, D, f, ...) at S states each: ``rhs(t (K, S),
  Y (K, S, n))``. A single case is K = 1. Every operation works on each case separately
  (elementwise ufuncs, stacked matrix products, per-matrix LAPACK calls), so a case's numbers do
  not depend on its batch-mates (docs/model.md §4.2, tested bit for bit).

The strains (Eqs. 7-10), the joint moments (Eqs. 5-11) and the mass matrix (§1.5) are each one
module-level function used by both classes.

Names: the formulas' h (link length), k (joint spring constant) and C (summation matrix, §1.2)
are ``link_m``, ``k_spring`` and ``C_sum`` in the code (in :mod:`eelpipe.solver.radau` h is the step
size and C the collocation nodes); ``K`` is the number of cases of an ensemble.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import muscle as mus
from .body import Body, make_body
from .fluid import taylor_force, taylor_force_derivative
from .params import ModelParams

Array = NDArray[np.float64]


class ChainBlowUp(RuntimeError):
    """Raised by the single-state wrappers when the state is no longer finite."""


def scatter_D(X: Array) -> Array:
    """X D for X (..., m, N-1) and the difference matrix D (psi = D phi): (..., m, N)."""
    out = np.zeros((*X.shape[:-1], X.shape[-1] + 1))
    out[..., :-1] -= X
    out[..., 1:] += X
    return out


def add_scatter_D(out: Array, X: Array) -> None:
    """``out += X D`` in place, for X (..., m, N-1) and out (..., m, N): the same numbers as
    ``out += scatter_D(X)`` (each column gets X_{j-1} - X_j in one addition) without its two
    temporaries of out's size."""
    out[..., 0] -= X[..., 0]
    out[..., 1:-1] += X[..., :-1] - X[..., 1:]
    out[..., -1] += X[..., -1]


# ---- the physics, once ------------------------------------------------------------------------
def strains(psi: Array, psid: Array, w: Array, two_w_h: Array, link_m: float,
            ) -> tuple[Array, Array, Array, Array, Array, Array]:
    """Delta_R, Delta_L, their rates and the arms L_R, L_L at every joint (§1.3, Eqs. 7-10).

    ``psi``, ``psid`` (..., N-1) joint angles (rad) and rates (rad/s); ``w`` half the lateral
    width (m) and ``two_w_h`` = 2 w / h, broadcastable; ``link_m`` the link length h (m)."""
    c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
    dR = c2 - 1.0 - two_w_h * s2
    dL = c2 - 1.0 + two_w_h * s2
    dRd = -0.5 * psid * (s2 + two_w_h * c2)
    dLd = -0.5 * psid * (s2 - two_w_h * c2)
    LR = w * c2 + 0.5 * link_m * s2
    LL = w * c2 - 0.5 * link_m * s2
    return dR, dL, dRd, dLd, LR, LL


def joint_moments(fL: Array, fR: Array, psi: Array, psid: Array, c: dict[str, Any],
                  ) -> tuple[Array, Array, Array]:
    """Muscle, elastic and damping joint moments (N m), any leading shape (§1.3).

    ``c`` holds the joint constants (broadcastable against the joints axis): ``k_spring`` (N),
    ``gam`` (N s), ``w`` (m), ``two_w_h``, ``EI_h`` = 2kw^2/h (N m), ``damp_h`` = 2 gamma w^2/h
    (N m s), ``tension_h`` (m; h/4 for 'linear', 0 for 'continuum'), ``link_m`` (h) and
    ``exact``."""
    if c["exact"]:
        # M_j = G_L L_L - G_R L_R, G = f + k Delta + gamma Delta_dot (Eqs. 5-10, sign A5)
        dR, dL, dRd, dLd, LR, LL = strains(psi, psid, c["w"], c["two_w_h"], c["link_m"])
        M_mus = fL * LL - fR * LR
        M_el = c["k_spring"] * (dL * LL - dR * LR)
        M_damp = c["gam"] * (dLd * LL - dRd * LR)
    else:
        # Eq. 11: (fL - fR) w + [2kw^2 - h^2/4 (fL + fR)] psi/h + 2 gamma w^2 psid/h
        # ('continuum': without the h^2/4 tension term, §7 A21)
        M_mus = (fL - fR) * c["w"] - c["tension_h"] * (fL + fR) * psi
        M_el = c["EI_h"] * psi
        M_damp = c["damp_h"] * psid
    return M_mus, M_el, M_damp


def mass_matrix(cos_phi: Array, sin_phi: Array, c: dict[str, Any]) -> Array:
    """M(q) (..., N+2, N+2) of §1.5 for link angles (..., N): total mass on the (x, y) block,
    couplings m^T B, and (h^2/4) C^T diag(m) C o cos(phi_j - phi_k) + diag(J)."""
    N = cos_phi.shape[-1]
    Mm = np.empty((*cos_phi.shape[:-1], N + 2, N + 2))
    blk = Mm[..., 2:, 2:]
    np.multiply(cos_phi[..., :, None], cos_phi[..., None, :], out=blk)
    blk += sin_phi[..., :, None] * sin_phi[..., None, :]
    blk *= c["Mc"]
    di = np.arange(N)
    blk[..., di, di] += c["J"]
    Mm[..., 0, 0] = c["M_tot"]
    Mm[..., 1, 1] = c["M_tot"]
    Mm[..., 0, 1] = Mm[..., 1, 0] = 0.0
    Mm[..., 0, 2:] = Mm[..., 2:, 0] = -c["hCtm"] * sin_phi
    Mm[..., 1, 2:] = Mm[..., 2:, 1] = c["hCtm"] * cos_phi
    return Mm


def muscle_lengths(psi_act: Array, Lm0_mm: float, two_w_h_act: Array) -> Array:
    """Muscle lengths L_m (mm), left then right, at the active joints (§3.3, Eqs. 7-8):
    ``psi_act`` (..., n_act) -> (..., 2 n_act)."""
    ps = 0.5 * psi_act
    c2, s2 = np.cos(ps), np.sin(ps)
    tws = two_w_h_act * s2
    base = c2 - 1.0
    return Lm0_mm * (1.0 + np.concatenate([base + tws, base - tws], axis=-1))


#: ModelParams fields read as one scalar shared by a whole ensemble (everything else a case
#: may change enters only through the per-case constant arrays)
_SHARED_FIELDS = ("n_links", "length_m", "muscle_model", "moment", "fluid", "vn_eps_m_s",
                  "P0_mN_mm2", "Lm0_mm", "ls0_mm", "mu_SE_mN_mm3", "se_smooth_mm",
                  "lambda2_per_mm2", "lc0_mm", "B_ce_mN_s_mm3", "fv_smooth_mN_mm2",
                  "alpha_p_s_mm", "alpha_m_s_mm", "alpha_max")


class Chain:
    """The eel model for one parameter set: constants, kinematics and output helpers.

    Layout of the state vector ``y`` (length ``n_state``):
    ``[0:N+2]`` q, ``[N+2:2N+4]`` qdot, then ``2*n_active`` CE lengths l_c (mm; left muscles then
    right muscles; only with ``muscle_model='hill'``), then 3 energy quadratures (J).
    The dynamics live in :class:`ChainEnsemble`; :meth:`rhs` and :meth:`jac` are its K = 1 case.
    """

    def __init__(self, p: ModelParams, body: Body | None = None) -> None:
        self.p = p
        self.body = body or make_body(p)
        b = self.body
        N, link_m = b.n, b.h
        self.N, self.link_m = N, link_m
        self.nq = N + 2
        # the summation matrix C_ij = [j <= i-1] + [2 <= j <= i]  (§1.2), so that
        # r_i = r_1 + h/2 sum_j C_ij tau_j (C_sum; h = link_m, the link length)
        i = np.arange(N)[:, None]
        j = np.arange(N)[None, :]
        self.C_sum = ((j <= i - 1).astype(float) + ((j >= 1) & (j <= i)).astype(float))
        m = b.mass
        self.m = m
        self.M_tot = float(m.sum())
        self.Ctm = self.C_sum.T @ m                                # (C^T m)_j
        self.Mc = (link_m * link_m / 4.0) * (self.C_sum.T * m) @ self.C_sum  # (h^2/4) C^T diag(m) C
        self.J = b.inertia
        # joints
        self.k_spring, self.gam, self.w = b.k, b.gamma, b.w
        self.EI = 2.0 * b.k * b.w**2                               # 2 k w^2
        self.damp = 2.0 * b.gamma * b.w**2                         # 2 gamma w^2
        self.two_w_h = 2.0 * b.w / link_m
        # muscles on the span [s_a, s_e] (§3.1): the active joints are a contiguous tail segment
        # (with 'cell', joints beyond s_e keep their muscle states with zero cross-section)
        s_a, s_e = p.s_active_L * p.length_m, p.s_active_end_L * p.length_m
        if p.active_edge == "cell":
            # active fraction of each joint's cell [s_j - h/2, s_j + h/2] within [s_a, s_e]
            lo = np.maximum(b.s_joint - 0.5 * link_m, s_a)
            hi = np.minimum(b.s_joint + 0.5 * link_m, s_e)
            frac = np.clip((hi - lo) / link_m, 0.0, 1.0)
            frac[frac < 1e-9] = 0.0
            self.active = np.nonzero(b.s_joint >= s_a - 0.5 * link_m)[0]
            weight = frac[self.active]
        else:
            self.active = np.nonzero(b.s_joint >= s_a - 1e-9 * link_m)[0]
            weight = (b.s_joint[self.active] <= s_e + 1e-9 * link_m).astype(float)
        self.n_act = self.active.size
        self.j0 = int(self.active[0]) if self.n_act else N - 1
        if self.n_act and not np.array_equal(self.active, np.arange(self.j0, N - 1)):
            raise ValueError("active joints must form the tail segment")  # pragma: no cover
        self.area_act = b.area_joint[self.active] * weight
        lag = mus.stimulus_phase_lag(b.s_joint[self.active], p)
        self.lag_L = lag
        self.lag_R = lag + 0.5
        self.calcium = mus.calcium_table(np.concatenate([self.lag_L, self.lag_R]), p)
        self.hill = p.muscle_model == "hill"
        self.n_lc = 2 * self.n_act if self.hill else 0
        self.i_lc = 2 * self.nq
        self.i_en = self.i_lc + self.n_lc
        self.n_state = self.i_en + 3
        # f = D sigma_ref a b chi (§3.4); sigma_ref = c E with force_scaling = relative
        self.force_scale = p.D * p.sigma_ref_effective_Pa
        self.exact = p.moment == "exact"
        # Eq. 11's tension term -(h^2/4)(f_L + f_R) psi/h, written as tension_h (f_L + f_R) psi:
        # h/4 for 'linear', 0 for 'continuum' (its h -> 0 limit, §7 A21)
        self._tension_h = 0.25 * link_m if p.moment == "linear" else 0.0
        # the same term in K_eff (§1.3): also present in the exact form, absent in 'continuum'
        self._keff_tension = 0.0 if p.moment == "continuum" else 0.25 * link_m**2
        self.fluid = p.fluid
        self.radius = b.radius
        #: per-case constants of the dynamics (what ChainEnsemble stacks)
        self.consts: dict[str, Any] = {
            "m": m, "M_tot": self.M_tot, "hCtm": 0.5 * link_m * self.Ctm, "Mc": self.Mc,
            "J": self.J, "k_spring": self.k_spring, "gam": self.gam, "w": self.w,
            "two_w_h": self.two_w_h,
            "EI_h": self.EI / link_m, "damp_h": self.damp / link_m, "tension_h": self._tension_h,
            "two_w_h_act": self.two_w_h[self.j0:],
            "cA2": self.force_scale * np.concatenate([self.area_act, self.area_act]),
            "radius": self.radius, "rho_f": p.rho_f_kg_m3, "mu_f": p.mu_f_Pa_s,
            "C_D": p.C_D, "C_T": p.C_T,
            "link_m": link_m, "exact": self.exact,
        }
        self._ensemble: ChainEnsemble | None = None

    @property
    def structure(self) -> tuple[Any, ...]:
        """What cases must share to be integrated as one ensemble."""
        return (self.N, self.link_m, self.hill, self.fluid, self.exact, self._tension_h, self.j0,
                self.n_act, self.n_state, tuple(getattr(self.p, f) for f in _SHARED_FIELDS))

    @property
    def ensemble(self) -> ChainEnsemble:
        """This case as a one-case :class:`ChainEnsemble` (built on first use)."""
        if self._ensemble is None:
            self._ensemble = ChainEnsemble([self])
        return self._ensemble

    # ---- initial state (§4.3): straight, at rest, head tip at the origin ---------------------
    def initial_state(self) -> Array:
        y = np.zeros(self.n_state)
        y[0] = self.link_m / 2.0
        if self.hill:
            y[self.i_lc:self.i_en] = mus.initial_lc_mm(self.p)
        return y

    # ---- kinematics (§1.2) -------------------------------------------------------------------
    def positions(self, q: Array) -> tuple[Array, Array]:
        """Link-centre positions (x_i, y_i), shape (..., N), for q of shape (..., N+2)."""
        phi = q[..., 2:]
        hx = 0.5 * self.link_m * np.cos(phi) @ self.C_sum.T
        hy = 0.5 * self.link_m * np.sin(phi) @ self.C_sum.T
        return q[..., :1] + hx, q[..., 1:2] + hy

    def velocities(self, q: Array, qd: Array) -> tuple[Array, Array]:
        """Link-centre velocities (vx_i, vy_i)."""
        phi, om = q[..., 2:], qd[..., 2:]
        vx = qd[..., :1] - 0.5 * self.link_m * (om * np.sin(phi)) @ self.C_sum.T
        vy = qd[..., 1:2] + 0.5 * self.link_m * (om * np.cos(phi)) @ self.C_sum.T
        return vx, vy

    def com(self, q: Array) -> tuple[Array, Array]:
        x, y = self.positions(q)
        return x @ self.m / self.M_tot, y @ self.m / self.M_tot

    def midline(self, q: Array) -> tuple[Array, Array]:
        """Head tip, the N-1 joints and the tail tip: N+1 points, shape (..., N+1)."""
        phi = q[..., 2:]
        c, s = np.cos(phi), np.sin(phi)
        x, y = self.positions(q)
        hx, hy = 0.5 * self.link_m * c, 0.5 * self.link_m * s
        px = np.concatenate([x[..., :1] - hx[..., :1], x + hx], axis=-1)
        py = np.concatenate([y[..., :1] - hy[..., :1], y + hy], axis=-1)
        return px, py

    # ---- muscles (§3) and joint moments (§1.3) -----------------------------------------------
    def strains(self, psi: Array, psid: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """Delta_R, Delta_L, their rates and the arms L_R, L_L at every joint (§1.3, Eqs. 7-10)."""
        return strains(psi, psid, self.w, self.two_w_h, self.link_m)

    def muscle_chi(self, t: float | Array, lc: Array, dL_act: Array, dR_act: Array,
                   ) -> tuple[Array, Array, Array, Array]:
        """Normalised muscle output chi (left, right) at active joints and dl_c/dt (mm/s).

        Works on one time (1-D arrays) or on many (``t`` of shape (nt,), arrays (nt, ...)).
        """
        caf, _ = self.calcium.caf(t)
        n = self.n_act
        if not self.hill:
            return caf[..., :n], caf[..., n:], np.zeros(0), caf
        p = self.p
        Lm = p.Lm0_mm * (1.0 + np.concatenate([dL_act, dR_act], axis=-1))  # L_m = L_m0 (1 + Delta)
        hl = mus.hill(Lm, lc, caf, p)                                      # SE stress (mN/mm^2)
        P, vc = hl["P"], hl["vc"]
        chi = P / p.P0_mN_mm2                                               # chi = P/P0 (§3.3)
        return chi[..., :n], chi[..., n:], vc, caf

    def joint_terms(self, t: float | Array, q: Array, qd: Array, lc: Array) -> dict[str, Array]:
        """Joint strains, muscle forces and moment parts (§1.3), for the case file.

        One state (q, qd 1-D) or many at once (t (nt,), q and qd (nt, N+2), lc (nt, n_lc)).
        """
        phi, om = q[..., 2:], qd[..., 2:]
        psi = phi[..., 1:] - phi[..., :-1]
        psid = om[..., 1:] - om[..., :-1]
        dR, dL, _dRd, _dLd, _LR, _LL = self.strains(psi, psid)
        act = self.active
        chiL, chiR, vc, caf = self.muscle_chi(t, lc, dL[..., act], dR[..., act])
        fL = np.zeros(psi.shape)
        fR = np.zeros(psi.shape)
        fL[..., act] = self.force_scale * self.area_act * chiL
        fR[..., act] = self.force_scale * self.area_act * chiR
        M_mus, M_el, M_damp = joint_moments(fL, fR, psi, psid, self.consts)
        return {"psi": psi, "psid": psid, "fL": fL, "fR": fR, "M_mus": M_mus, "M_el": M_el,
                "M_damp": M_damp, "vc": vc, "caf": caf, "dL": dL, "dR": dR}

    def elastic_energy(self, q: Array) -> Array:
        """Elastic energy (J) of the joint springs, consistent with the chosen moment form."""
        psi = q[..., 3:] - q[..., 2:-1]
        if self.exact:
            c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
            dR = c2 - 1.0 - self.two_w_h * s2
            dL = c2 - 1.0 + self.two_w_h * s2
            return (0.5 * self.k_spring * self.link_m * (dL**2 + dR**2)).sum(axis=-1)
        return (0.5 * self.EI * psi**2 / self.link_m).sum(axis=-1)

    def kinetic_energy(self, q: Array, qd: Array) -> Array:
        vx, vy = self.velocities(q, qd)
        return 0.5 * ((vx**2 + vy**2) @ self.m) + 0.5 * (qd[..., 2:] ** 2 @ self.J)

    def water_force(self, q: Array, qd: Array, dv_m_s: Array | None = None,
                    ) -> tuple[Array, Array]:
        """Net water force on the whole body (F_x, F_y) in N, shape (...,), for q and qd of
        shape (..., N+2): the sum over links of h W_i (Taylor's law, §2, the right-hand side's
        ``vn_eps``), with every link's velocity shifted by ``dv_m_s`` (2,) m/s if given (a
        uniform change of the swimming speed). The only external force on the chain, so its
        cycle mean is the body's change of momentum (§4.3, the force-balance speed restart)."""
        vx, vy = self.velocities(q, qd)
        phi = q[..., 2:]
        return self.water_force_at(vx, vy, np.cos(phi), np.sin(phi), dv_m_s)

    def water_force_at(self, vx: Array, vy: Array, cos_phi: Array, sin_phi: Array,
                       dv_m_s: Array | None = None) -> tuple[Array, Array]:
        """:meth:`water_force` from the link-centre velocities (vx, vy) and link tangents
        (cos, sin), shape (..., N), e.g. computed once for many velocity shifts ``dv_m_s``."""
        if not self.fluid:
            zero = np.zeros(vx.shape[:-1])
            return zero, zero.copy()
        if dv_m_s is not None:
            vx, vy = vx + dv_m_s[0], vy + dv_m_s[1]
        p = self.p
        Wx, Wy = taylor_force(vx, vy, cos_phi, sin_phi, self.radius, p.rho_f_kg_m3,
                              p.mu_f_Pa_s, p.C_D, p.C_T, p.vn_eps_m_s)
        return self.link_m * Wx.sum(axis=-1), self.link_m * Wy.sum(axis=-1)

    def mass_matrix(self, phi: Array) -> Array:
        """M(q) (N+2, N+2) at link angles ``phi`` (§1.5)."""
        return mass_matrix(np.cos(phi), np.sin(phi), self.consts)

    # ---- single-state wrappers of the ensemble's dynamics -------------------------------------
    def rhs(self, t: float, y: Array) -> Array:
        """dy/dt at one state (for scipy's ``solve_ivp`` and tests); raises :class:`ChainBlowUp`
        when the result is not finite."""
        dy = self.ensemble.rhs(np.array([[float(t)]]), y[None, None, :])[0, 0]
        if not np.all(np.isfinite(dy)):
            raise ChainBlowUp(f"right-hand side not finite at t = {float(t):.6g} s")
        return dy

    def jac(self, t: float, y: Array) -> Array:
        """The structured Jacobian (:meth:`ChainEnsemble.jacobian`) as a dense matrix.

        Kept: d(qdot)/dqdot = I; the joint spring, dashpot and muscle-force terms of the
        generalised forces (tridiagonal in the link angles), premultiplied by M(q)^-1; the water
        forces' velocity derivatives; the CE equations d(v_c)/d(psi, l_c). Dropped (non-stiff,
        rates << 1/step): the dependence of M(q) on q, the centripetal terms, the water forces'
        angle derivatives. A simplified Newton iteration only needs an approximate Jacobian;
        accuracy is controlled by the error estimate.
        """
        J = self.ensemble.jacobian(np.array([float(t)]), y[None, :])
        return dense_jacobian(self, {key: v[0] for key, v in J.items()})

    # ---- output helpers ---------------------------------------------------------------------
    def k_eff_min(self, q: Array, t: float, lc: Array) -> float:
        """min over joints of K_eff = 2kw^2 - h^2/4 (f_L + f_R) (N m^2); <= 0 means buckling.

        With ``moment = 'continuum'`` the tension term is absent and K_eff = 2kw^2 > 0."""
        jt = self.joint_terms(t, q, np.zeros_like(q), lc)
        return float(np.min(self.k_eff(jt["fL"], jt["fR"])))

    def k_eff(self, fL: Array, fR: Array) -> Array:
        """K_eff = 2kw^2 - h^2/4 (f_L + f_R) per joint (N m^2, §1.3) for forces (..., N-1);
        2kw^2 with ``moment = 'continuum'`` (no tension term)."""
        return self.EI - self._keff_tension * (fL + fR)


def dense_jacobian(ch: Chain, J: dict[str, Array]) -> Array:
    """Assemble the dense (n_state, n_state) Jacobian of one case from the parts that
    :meth:`ChainEnsemble.jacobian` returns (for tests and scipy; the solver uses the parts)."""
    nq = ch.nq
    MD = J["MD"]
    Jm = np.zeros((ch.n_state, ch.n_state))
    Jm[:nq, nq:2 * nq] = np.eye(nq)
    # d(Delta M)/d(phi) = -D^T diag(dM/dpsi) D,  psi = D phi
    Jm[nq:2 * nq, 2:nq] = -scatter_D(MD * J["dM_dpsi"])
    Jm[nq:2 * nq, nq:2 * nq] = J["J_vv"]
    if ch.hill:
        jidx = np.concatenate([ch.active, ch.active])
        cols = np.arange(ch.i_lc, ch.i_en)
        Jm[nq:2 * nq, cols] = -MD[:, jidx] * J["dMj_dlc"]
        Jm[cols, cols] = J["dvc_dlc"]
        dv_dpsi = J["dvc_dpsi"]
        Jm[cols, 2 + jidx] = -dv_dpsi                       # psi_j = phi_{j+1} - phi_j
        Jm[cols, 3 + jidx] = dv_dpsi
    return Jm


class ChainEnsemble:
    """The dynamics of K cases of one structure (:attr:`Chain.structure`), batched.

    Per-case constants are stacked with a leading case axis and a broadcast state axis:
    shape (K, 1, ...). Every method takes ``idx``, the cases (indices into the ensemble) that the
    leading axis of its arguments holds (default: all, in order).
    """

    def __init__(self, chains: list[Chain]) -> None:
        if not chains:
            raise ValueError("an ensemble needs at least one case")
        ch0 = chains[0]
        for ch in chains[1:]:
            if ch.structure != ch0.structure:
                raise ValueError("cases of different structure (N, muscle model, moment form, "
                                 "Hill constants, ...) cannot share an ensemble")
        self.chains = chains
        self.K = len(chains)
        self.p0 = ch0.p
        for name in ("N", "link_m", "nq", "hill", "fluid", "exact", "j0", "n_act", "active",
                     "i_lc", "i_en", "n_state", "n_lc", "C_sum"):
            setattr(self, name, getattr(ch0, name))
        self._hCT = 0.5 * self.link_m * self.C_sum.T
        self.vn_eps = ch0.p.vn_eps_m_s
        stacked: dict[str, Any] = {}
        for key, v0 in ch0.consts.items():
            if key in ("link_m", "exact"):
                stacked[key] = v0
                continue
            arr = np.stack([np.asarray(ch.consts[key], dtype=float) for ch in chains])
            if arr.ndim == 1 and key != "M_tot":
                arr = arr[:, None]                  # a scalar per case: (K, 1, 1)
            stacked[key] = arr.reshape(self.K, 1, *arr.shape[1:])          # (K, 1, ...)
        self._consts = stacked
        self._cache: dict[bytes, dict[str, Any]] = {}
        #: S -> (times (K, S), CaF (K, S, 2 n_act)) of each case's last :meth:`caf` call
        self._caf_memo: dict[int, tuple[Array, Array]] = {}
        # calcium: one flat table of every case's Hermite coefficients
        tables = [ch.calcium for ch in chains]
        self._tables = tables
        self._calcium_stacked = all(isinstance(tb, mus.CalciumTable) for tb in tables) and \
            len({tb.n_per_cycle for tb in tables}) == 1
        if self._calcium_stacked:
            base = np.cumsum([0] + [tb.coef.shape[1] for tb in tables[:-1]])
            self._coef = np.concatenate([tb.coef for tb in tables], axis=1)
            self._npc = tables[0].n_per_cycle
            cal = {"f": np.array([tb.f for tb in tables]).reshape(self.K, 1, 1),
                   "offset": np.stack([tb.offset for tb in tables])[:, None, :],
                   "n_tab": np.array([tb.n_tab for tb in tables], dtype=float
                                     ).reshape(self.K, 1, 1),
                   "row0": np.stack([b + tb.row0 for b, tb in zip(base, tables, strict=True)]
                                    )[:, None, :]}
            self._consts.update({"cal_" + key: v for key, v in cal.items()})

    # ---- per-case constants of a subset ---------------------------------------------------------
    def consts(self, idx: Array | None) -> dict[str, Any]:
        if idx is None or (len(idx) == self.K and np.array_equal(idx, np.arange(self.K))):
            return self._consts
        key = np.asarray(idx, dtype=np.int64).tobytes()
        c = self._cache.get(key)
        if c is None:
            if len(self._cache) > 64:
                self._cache.clear()
            c = _ConstSubset(self._consts, np.array(idx, dtype=np.int64))
            self._cache[key] = c
        return c

    def caf(self, t: Array, idx: Array | None, c: dict[str, Any]) -> Array:
        """CaF (K, S, 2 n_act) of every muscle at times ``t`` (K, S) (§3.2).

        The last values of each case are kept, per number of time points S: the Newton
        iterations of a step evaluate the same stage times again (right-hand side and stage
        system), and a case whose times are those of its last call gets its kept row. The
        arithmetic is elementwise, so a row is the same whether computed alone, in a batch or
        kept."""
        if not self._calcium_stacked:
            ids = range(self.K) if idx is None else idx
            return np.stack([np.broadcast_to(self._tables[i].caf_value(t[j]),
                                             (t.shape[1], 2 * self.n_act))
                             for j, i in enumerate(ids)])
        ids = np.arange(self.K) if idx is None else np.asarray(idx, dtype=np.int64)
        memo = self._caf_memo.get(t.shape[1])
        if memo is None:
            memo = (np.full((self.K, t.shape[1]), np.nan),
                    np.zeros((self.K, t.shape[1], 2 * self.n_act)))
            self._caf_memo[t.shape[1]] = memo
        t_kept, caf_kept = memo
        miss = ~np.all(t_kept[ids] == t, axis=1)
        out = caf_kept[ids]
        if miss.any():
            rows = np.nonzero(miss)[0]
            # the same arithmetic as CalciumTable._coefficients, per case
            x = (c["cal_f"][rows] * t[rows, :, None] + c["cal_offset"][rows]) * self._npc
            idx_tab, tt = mus.table_position(x, c["cal_n_tab"][rows], self._npc,
                                             c["cal_row0"][rows])
            c0, c1, c2, c3 = self._coef[:, idx_tab]
            out[rows] = ((c3 * tt + c2) * tt + c1) * tt + c0
            t_kept[ids[rows]] = t[rows]
            caf_kept[ids[rows]] = out[rows]
        return out

    # ---- the right-hand side (§1.5 reduced equations, §1.3 moments, §3 muscles, §2 water) ------
    def rhs(self, t: Array, Y: Array, idx: Array | None = None) -> Array:
        """dy/dt for ``t`` (K, S) and ``Y`` (K, S, n_state) -> (K, S, n_state).

        A case whose state has blown up gets non-finite rows (no exception: its batch-mates go
        on); the caller decides what that means."""
        c = self.consts(idx)
        _N, link_m, nq = self.N, self.link_m, self.nq
        p = self.p0
        phi = Y[..., 2:nq]
        om = Y[..., nq + 2:2 * nq]
        cs, sn = np.cos(phi), np.sin(phi)
        om2 = om * om
        B4 = np.stack([om * sn, om * cs, om2 * cs, om2 * sn])         # (4, K, S, N)
        P4 = B4 @ self._hCT                                            # (h/2) C (.)  (§1.2)
        vx = Y[..., nq:nq + 1] - P4[0]                                 # link-centre velocities
        vy = Y[..., nq + 1:nq + 2] + P4[1]
        psi = phi[..., 1:] - phi[..., :-1]
        psid = om[..., 1:] - om[..., :-1]
        j0 = self.j0
        n = self.n_act
        caf = self.caf(t, idx, c)
        if self.hill:
            Lm = muscle_lengths(psi[..., j0:], p.Lm0_mm, c["two_w_h_act"])   # Eqs. 7-8
            hl = mus.hill(Lm, Y[..., self.i_lc:self.i_en], caf, p)
            vc = hl["vc"]
            f_act = c["cA2"] * (hl["P"] / p.P0_mN_mm2)                        # §3.4
        else:
            f_act = c["cA2"] * caf
        fL = np.zeros(psi.shape)
        fR = np.zeros(psi.shape)
        fL[..., j0:] = f_act[..., :n]
        fR[..., j0:] = f_act[..., n:]
        M_mus, M_el, M_damp = joint_moments(fL, fR, psi, psid, c)
        Mj = M_mus + M_el + M_damp
        dM = np.empty(phi.shape)
        dM[..., 0] = Mj[..., 0]
        np.subtract(Mj[..., 1:], Mj[..., :-1], out=dM[..., 1:-1])
        dM[..., -1] = -Mj[..., -1]
        m = c["m"]
        # g = h W - m alpha, alpha = -(h/2) C (om^2 tau)
        if self.fluid:
            Wx, Wy = taylor_force(vx, vy, cs, sn, c["radius"], c["rho_f"], c["mu_f"],
                                  c["C_D"], c["C_T"], self.vn_eps)
            P_fluid = link_m * (np.einsum("...i,...i->...", Wx, vx)
                           + np.einsum("...i,...i->...", Wy, vy))
            G2 = np.stack([link_m * Wx + m * P4[2], link_m * Wy + m * P4[3]])
        else:
            P_fluid = np.zeros(phi.shape[:-1])
            G2 = np.stack([m * P4[2], m * P4[3]])
        CG = G2 @ self.C_sum                                           # C^T g
        R = np.empty((*phi.shape[:-1], nq))
        R[..., 0] = G2[0].sum(axis=-1)
        R[..., 1] = G2[1].sum(axis=-1)
        R[..., 2:] = 0.5 * link_m * (cs * CG[1] - sn * CG[0]) + dM
        Mm = mass_matrix(cs, sn, c)                                    # (K, S, nq, nq)
        acc = _solve_stack(Mm, R)
        dy = np.empty_like(Y)
        dy[..., :nq] = Y[..., nq:2 * nq]
        dy[..., nq:2 * nq] = acc
        if self.hill:
            dy[..., self.i_lc:self.i_en] = vc
        dy[..., self.i_en] = -np.einsum("...i,...i->...", M_mus, psid)     # muscle power in
        dy[..., self.i_en + 1] = -P_fluid                                  # power into water
        dy[..., self.i_en + 2] = np.einsum("...i,...i->...", M_damp, psid)  # viscous loss
        return dy

    # ---- the Jacobian's parts ---------------------------------------------------------------------
    def joint_derivatives(self, t: Array, Y: Array, idx: Array | None = None,
                          ) -> dict[str, Array]:
        """The stiff, muscle-regime-dependent Jacobian entries at ``t`` (K, S), ``Y`` (K, S, n):

        ``dM_dpsi``, ``dM_dpsid`` (K, S, N-1): d(joint moment)/d(psi, psi_dot);
        ``dMj_dlc`` (K, S, 2 n_act): d(moment at the muscle's joint)/d(l_c);
        ``dvc_dpsi``, ``dvc_dlc`` (K, S, 2 n_act): derivatives of the CE velocity (Hill only).
        """
        c = self.consts(idx)
        _N, link_m, nq = self.N, self.link_m, self.nq
        p = self.p0
        phi = Y[..., 2:nq]
        psi = phi[..., 1:] - phi[..., :-1]
        psid = Y[..., nq + 3:2 * nq] - Y[..., nq + 2:2 * nq - 1]
        w, k_spring = c["w"], c["k_spring"]
        dR, dL, _dRd, _dLd, LR, LL = strains(psi, psid, w, c["two_w_h"], link_m)
        j0, n = self.j0, self.n_act
        cA = c["cA2"]
        caf = self.caf(t, idx, c)
        fL = np.zeros(psi.shape)
        fR = np.zeros(psi.shape)
        dfL_dD = np.zeros(psi.shape)
        dfR_dD = np.zeros(psi.shape)
        out: dict[str, Array] = {}
        if self.hill:
            lc = Y[..., self.i_lc:self.i_en]
            Lm = p.Lm0_mm * (1.0 + np.concatenate([dL[..., j0:], dR[..., j0:]], axis=-1))
            hl = mus.hill(Lm, lc, caf, p, derivatives=True)
            f_act = cA * (hl["P"] / p.P0_mN_mm2)
            dP_dDelta = hl["dP_dLm"] * p.Lm0_mm
            df_dD = cA * (dP_dDelta / p.P0_mN_mm2)
            dfL_dD[..., j0:], dfR_dD[..., j0:] = df_dD[..., :n], df_dD[..., n:]
            dchi_dlc = hl["dP_dlc"] / p.P0_mN_mm2
        else:
            f_act = cA * caf
        fL[..., j0:], fR[..., j0:] = f_act[..., :n], f_act[..., n:]
        dDL_dpsi = LL / link_m
        dDR_dpsi = -LR / link_m
        if self.exact:
            c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
            dLR = -0.5 * w * s2 + 0.25 * link_m * c2
            dLL = -0.5 * w * s2 - 0.25 * link_m * c2
            GL = fL + k_spring * dL
            GR = fR + k_spring * dR
            out["dM_dpsi"] = ((k_spring * dDL_dpsi + dfL_dD * dDL_dpsi) * LL + GL * dLL
                              - (k_spring * dDR_dpsi + dfR_dD * dDR_dpsi) * LR - GR * dLR)
            out["dM_dpsid"] = c["gam"] * (LL**2 + LR**2) / link_m
            dM_dfL, dM_dfR = LL, -LR
        else:   # study Eq. 11 (continuum: tension_h = 0)
            th = c["tension_h"]
            dM_dfL = w - th * psi
            dM_dfR = -w - th * psi
            out["dM_dpsi"] = (c["EI_h"] - th * (fL + fR)
                              + dM_dfL * dfL_dD * dDL_dpsi + dM_dfR * dfR_dD * dDR_dpsi)
            out["dM_dpsid"] = np.broadcast_to(c["damp_h"], psi.shape)
        if self.hill:
            out["dMj_dlc"] = np.concatenate([dM_dfL[..., j0:] * cA[..., :n] * dchi_dlc[..., :n],
                                             dM_dfR[..., j0:] * cA[..., n:] * dchi_dlc[..., n:]],
                                            axis=-1)
            out["dvc_dlc"] = hl["dvc_dlc"]
            out["dvc_dpsi"] = hl["dvc_dP"] * dP_dDelta * np.concatenate(
                [dDL_dpsi[..., j0:], dDR_dpsi[..., j0:]], axis=-1)
        return out

    def jacobian(self, t: Array, y: Array, idx: Array | None = None) -> dict[str, Array]:
        """The structured Jacobian's parts at one state per case, ``t`` (K,), ``y`` (K, n):

        ``Minv`` (K, nq, nq) = M(q)^-1, ``MD`` (K, nq, N-1) = M^-1 D^T, ``J_vv`` (K, nq, nq) =
        d(qddot)/d(qdot) (dashpots and water), and the joint derivatives of
        :meth:`joint_derivatives` at that state (K, ...). :func:`dense_jacobian` assembles one
        case's dense matrix from them (what is kept and dropped: :meth:`Chain.jac`)."""
        c = self.consts(idx)
        nq = self.nq
        d = {key: v[:, 0]
             for key, v in self.joint_derivatives(t[:, None], y[:, None, :], idx).items()}
        phi = y[:, 2:nq]
        cs, sn = np.cos(phi), np.sin(phi)
        Mm = mass_matrix(cs, sn, {key: c[key][:, 0] for key in ("Mc", "J", "M_tot", "hCtm")})
        Minv = _inv_stack(Mm)
        MD = Minv[:, :, 3:] - Minv[:, :, 2:-1]                      # M^-1 D^T, (K, nq, N-1)
        J_vv = np.zeros((y.shape[0], nq, nq))
        J_vv[:, :, 2:] = -scatter_D(MD * d["dM_dpsid"][:, None, :])
        if self.fluid:
            J_vv = J_vv + Minv @ self._fluid_dR_dqd(cs, sn, y[:, nq:2 * nq], c)
        d.update({"Minv": Minv, "MD": MD, "J_vv": J_vv})
        return d

    def _fluid_dR_dqd(self, cs: Array, sn: Array, qd: Array, c: dict[str, Any]) -> Array:
        """d R / d qdot of the water forces (K, nq, nq): sum_i h G_i^T (dW_i/dv_i) G_i (§2), with
        dW_i/dv_i from :func:`eelpipe.model.fluid.taylor_force_derivative` and G_i the link
        centre's velocity as a function of qdot."""
        link_m, N, nq = self.link_m, self.N, self.nq
        om = qd[:, 2:]
        # stacked products (K, 1, N) @ (N, N): each case its own BLAS call (no batch-mates)
        vx = qd[:, :1] - ((om * sn)[:, None, :] @ self._hCT)[:, 0]
        vy = qd[:, 1:2] + ((om * cs)[:, None, :] @ self._hCT)[:, 0]
        eps = max(self.vn_eps, 1e-9)                  # keep the derivative finite at v_n = 0
        Wxx, Wxy, Wyx, Wyy = taylor_force_derivative(
            vx, vy, cs, sn, c["radius"][:, 0], c["rho_f"][:, 0], c["mu_f"][:, 0],
            c["C_D"][:, 0], c["C_T"][:, 0], eps)
        K = cs.shape[0]
        Gx = np.zeros((K, N, nq))
        Gy = np.zeros((K, N, nq))
        Gx[:, :, 0] = 1.0
        Gy[:, :, 1] = 1.0
        Gx[:, :, 2:] = -0.5 * link_m * self.C_sum * sn[:, None, :]
        Gy[:, :, 2:] = 0.5 * link_m * self.C_sum * cs[:, None, :]
        GxT, GyT = Gx.transpose(0, 2, 1), Gy.transpose(0, 2, 1)
        return link_m * (GxT @ (Wxx[..., None] * Gx + Wxy[..., None] * Gy)
                    + GyT @ (Wyx[..., None] * Gx + Wyy[..., None] * Gy))


class _ConstSubset(dict):
    """The per-case constants (:meth:`ChainEnsemble.consts`) of a subset ``idx`` of the cases,
    each one indexed on its first use (a right-hand side reads about half of them)."""

    def __init__(self, consts: dict[str, Any], idx: Array) -> None:
        super().__init__()
        self._consts, self._idx = consts, idx

    def __missing__(self, key: str) -> Any:
        v = self._consts[key]
        value = v[self._idx] if isinstance(v, np.ndarray) else v
        self[key] = value
        return value


def _solve_stack(M: Array, R: Array) -> Array:
    """Solve M x = R for stacks M (..., n, n), R (..., n), one LAPACK call per matrix; a singular
    or non-finite system gives NaN for that matrix only."""
    try:
        return np.linalg.solve(M, R[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(R.shape, np.nan)
        flatM = M.reshape(-1, *M.shape[-2:])
        flatR = R.reshape(-1, R.shape[-1])
        flat = out.reshape(-1, R.shape[-1])
        for i in range(flatM.shape[0]):
            with contextlib.suppress(np.linalg.LinAlgError):
                flat[i] = np.linalg.solve(flatM[i], flatR[i])
        return out


def _inv_stack(M: Array) -> Array:
    """Inverse of each matrix of a stack (..., n, n); NaN where one is singular."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        out = np.full(M.shape, np.nan)
        for i in range(M.shape[0]):
            with contextlib.suppress(np.linalg.LinAlgError):
                out[i] = np.linalg.inv(M[i])
        return out
