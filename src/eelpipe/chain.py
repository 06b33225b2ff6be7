"""Chain dynamics in reduced coordinates (docs/model.md §1.2, §1.3, §1.5).

Generalised coordinates q = (x_1, y_1, phi_1..phi_N): the centre of the head link and the link
angles; pin joints and rigid links hold by construction. The right-hand side of

    y = (q, qdot, l_c[muscles], W_muscle, W_fluid, W_damping)

is ``Chain.rhs(t, y)``; the last three states are energy quadratures (J) used for the energy
balance (muscle work in, fluid dissipation and internal damping out).

Everything is vectorised over links and joints; constant matrices are built once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack, lu_factor, lu_solve

from . import muscle as mus
from .body import Body, make_body
from .fluid import taylor_force
from .params import ModelParams
from .radau import A_INV, A

Array = NDArray[np.float64]


def _scatter_D(X: Array) -> Array:
    """X D for X (..., m, N-1) and the difference matrix D (psi = D phi): (..., m, N)."""
    out = np.zeros((*X.shape[:-1], X.shape[-1] + 1))
    out[..., :-1] -= X
    out[..., 1:] += X
    return out


class ChainBlowUp(RuntimeError):
    """Raised from the right-hand side when the state is no longer finite."""


class Chain:
    """Right-hand side of the eel model for one parameter set.

    Layout of the state vector ``y`` (length ``n_state``):
    ``[0:N+2]`` q, ``[N+2:2N+4]`` qdot, then ``2*n_active`` CE lengths l_c (mm; left muscles then
    right muscles; only with ``muscle_model='hill'``), then 3 energy quadratures (J).
    """

    def __init__(self, p: ModelParams, body: Body | None = None) -> None:
        self.p = p
        self.body = body or make_body(p)
        b = self.body
        N, h = b.n, b.h
        self.N, self.h = N, h
        self.nq = N + 2
        # C_ij = [j <= i-1] + [2 <= j <= i]  (§1.2), so r_i = r_1 + h/2 sum_j C_ij tau_j
        i = np.arange(N)[:, None]
        j = np.arange(N)[None, :]
        self.C = ((j <= i - 1).astype(float) + ((j >= 1) & (j <= i)).astype(float))
        m = b.mass
        self.m = m
        self.M_tot = float(m.sum())
        self.Ctm = self.C.T @ m                                    # (C^T m)_j
        self.Mc = (h * h / 4.0) * (self.C.T * m) @ self.C          # (h^2/4) C^T diag(m) C
        self.J = b.inertia
        # joints
        self.k, self.gam, self.w = b.k, b.gamma, b.w
        self.EI = 2.0 * b.k * b.w**2                               # 2 k w^2
        self.damp = 2.0 * b.gamma * b.w**2                         # 2 gamma w^2
        self.two_w_h = 2.0 * b.w / h
        # muscles on the span [s_a, s_e] (§3.1): the active joints are a contiguous tail segment
        # (with 'cell', joints beyond s_e keep their muscle states with zero cross-section)
        s_a, s_e = p.s_active_L * p.length_m, p.s_active_end_L * p.length_m
        if p.active_edge == "cell":
            # active fraction of each joint's cell [s_j - h/2, s_j + h/2] within [s_a, s_e]
            lo = np.maximum(b.s_joint - 0.5 * h, s_a)
            hi = np.minimum(b.s_joint + 0.5 * h, s_e)
            frac = np.clip((hi - lo) / h, 0.0, 1.0)
            frac[frac < 1e-9] = 0.0
            self.active = np.nonzero(b.s_joint >= s_a - 0.5 * h)[0]
            weight = frac[self.active]
        else:
            self.active = np.nonzero(b.s_joint >= s_a - 1e-9 * h)[0]
            weight = (b.s_joint[self.active] <= s_e + 1e-9 * h).astype(float)
        self.n_act = self.active.size
        self.area_act = b.area_joint[self.active] * weight
        lag = mus.stimulus_phase_lag(b.s_joint[self.active], p)
        self.lag_L = lag
        self.lag_R = lag + 0.5
        self.calcium = mus.CalciumTable(np.concatenate([self.lag_L, self.lag_R]), p)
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
        self._tension_h = 0.25 * h if p.moment == "linear" else 0.0
        # the same term in K_eff (§1.3): also present in the exact form, absent in 'continuum'
        self._keff_tension = 0.0 if p.moment == "continuum" else 0.25 * h**2
        self.fluid = p.fluid
        self.radius = b.radius
        self.nfev = 0
        # buffers and constants of the fast right-hand side
        self._j0 = int(self.active[0]) if self.n_act else N - 1
        if self.n_act and not np.array_equal(self.active, np.arange(self._j0, N - 1)):
            raise ValueError("active joints must form the tail segment")  # pragma: no cover
        self._cA2 = self.force_scale * np.concatenate([self.area_act, self.area_act])
        self._Lm0 = p.Lm0_mm
        self._fL = np.zeros(N - 1)
        self._fR = np.zeros(N - 1)
        self._EI_h = self.EI / h
        self._damp_h = self.damp / h
        self._hCT = 0.5 * h * self.C.T
        self._buf4 = np.empty((4, N))
        self._buf2 = np.empty((2, N))
        self._Mbuf = np.empty((N + 2, N + 2), order="F")
        self._diagN = np.diag_indices(N)

    # ---- initial state (§4.3): straight, at rest, head tip at the origin ---------------------
    def initial_state(self) -> Array:
        y = np.zeros(self.n_state)
        y[0] = self.h / 2.0
        if self.hill:
            y[self.i_lc:self.i_en] = mus.initial_lc_mm(self.p)
        return y

    # ---- kinematics (§1.2) -------------------------------------------------------------------
    def positions(self, q: Array) -> tuple[Array, Array]:
        """Link-centre positions (x_i, y_i), shape (..., N), for q of shape (..., N+2)."""
        phi = q[..., 2:]
        hx = 0.5 * self.h * np.cos(phi) @ self.C.T
        hy = 0.5 * self.h * np.sin(phi) @ self.C.T
        return q[..., :1] + hx, q[..., 1:2] + hy

    def velocities(self, q: Array, qd: Array) -> tuple[Array, Array]:
        """Link-centre velocities (vx_i, vy_i)."""
        phi, om = q[..., 2:], qd[..., 2:]
        vx = qd[..., :1] - 0.5 * self.h * (om * np.sin(phi)) @ self.C.T
        vy = qd[..., 1:2] + 0.5 * self.h * (om * np.cos(phi)) @ self.C.T
        return vx, vy

    def com(self, q: Array) -> tuple[Array, Array]:
        x, y = self.positions(q)
        return x @ self.m / self.M_tot, y @ self.m / self.M_tot

    def midline(self, q: Array) -> tuple[Array, Array]:
        """Head tip, the N-1 joints and the tail tip: N+1 points, shape (..., N+1)."""
        phi = q[..., 2:]
        c, s = np.cos(phi), np.sin(phi)
        x, y = self.positions(q)
        hx, hy = 0.5 * self.h * c, 0.5 * self.h * s
        px = np.concatenate([x[..., :1] - hx[..., :1], x + hx], axis=-1)
        py = np.concatenate([y[..., :1] - hy[..., :1], y + hy], axis=-1)
        return px, py

    # ---- muscles (§3) ------------------------------------------------------------------------
    def strains(self, psi: Array, psid: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """Delta_R, Delta_L, their rates and the arms L_R, L_L at every joint (§1.3, Eqs. 7-10)."""
        c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
        tw = self.two_w_h
        dR = c2 - 1.0 - tw * s2
        dL = c2 - 1.0 + tw * s2
        dRd = -0.5 * psid * (s2 + tw * c2)
        dLd = -0.5 * psid * (s2 - tw * c2)
        LR = self.w * c2 + 0.5 * self.h * s2
        LL = self.w * c2 - 0.5 * self.h * s2
        return dR, dL, dRd, dLd, LR, LL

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

    # ---- joint moments (§1.3) ----------------------------------------------------------------
    def joint_terms(self, t: float | Array, q: Array, qd: Array, lc: Array) -> dict[str, Array]:
        """Joint strains, muscle forces and moment parts (§1.3); readable reference version.

        One state (q, qd 1-D) or many at once (t (nt,), q and qd (nt, N+2), lc (nt, n_lc)).
        """
        phi, om = q[..., 2:], qd[..., 2:]
        psi = phi[..., 1:] - phi[..., :-1]
        psid = om[..., 1:] - om[..., :-1]
        dR, dL, dRd, dLd, LR, LL = self.strains(psi, psid)
        act = self.active
        chiL, chiR, vc, caf = self.muscle_chi(t, lc, dL[..., act], dR[..., act])
        fL = np.zeros(psi.shape)
        fR = np.zeros(psi.shape)
        fL[..., act] = self.force_scale * self.area_act * chiL
        fR[..., act] = self.force_scale * self.area_act * chiR
        h = self.h
        if self.exact:
            # M_j = G_L L_L - G_R L_R, G = f + k Delta + gamma Delta_dot (Eqs. 5-10, sign A5)
            M_mus = fL * LL - fR * LR
            M_el = self.k * (dL * LL - dR * LR)
            M_damp = self.gam * (dLd * LL - dRd * LR)
        else:
            # linear form (study Eq. 11): (fL - fR) w + [2kw^2 - h^2/4 (fL + fR)] psi/h + 2 gamma w^2 psid/h
            # (continuum: without the h^2/4 tension term, §7 A21)
            M_mus = (fL - fR) * self.w - self._tension_h * (fL + fR) * psi
            M_el = self.EI * psi / h
            M_damp = self.damp * psid / h
        return {"psi": psi, "psid": psid, "fL": fL, "fR": fR, "M_mus": M_mus, "M_el": M_el,
                "M_damp": M_damp, "vc": vc, "caf": caf, "dL": dL, "dR": dR}

    def elastic_energy(self, q: Array) -> Array:
        """Elastic energy (J) of the joint springs, consistent with the chosen moment form."""
        psi = q[..., 3:] - q[..., 2:-1]
        if self.exact:
            c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
            dR = c2 - 1.0 - self.two_w_h * s2
            dL = c2 - 1.0 + self.two_w_h * s2
            return (0.5 * self.k * self.h * (dL**2 + dR**2)).sum(axis=-1)
        return (0.5 * self.EI * psi**2 / self.h).sum(axis=-1)

    def kinetic_energy(self, q: Array, qd: Array) -> Array:
        vx, vy = self.velocities(q, qd)
        return 0.5 * ((vx**2 + vy**2) @ self.m) + 0.5 * (qd[..., 2:] ** 2 @ self.J)

    # ---- mass matrix and generalised forces (§1.5) -------------------------------------------
    def mass_matrix(self, phi: Array) -> Array:
        N = self.N
        c, s = np.cos(phi), np.sin(phi)
        Mm = np.empty((N + 2, N + 2))
        Mm[0, 0] = Mm[1, 1] = self.M_tot
        Mm[0, 1] = Mm[1, 0] = 0.0
        hx = -0.5 * self.h * self.Ctm * s           # m^T B^x
        hy = 0.5 * self.h * self.Ctm * c            # m^T B^y
        Mm[0, 2:] = Mm[2:, 0] = hx
        Mm[1, 2:] = Mm[2:, 1] = hy
        blk = self.Mc * (np.outer(c, c) + np.outer(s, s))
        blk[np.diag_indices(N)] += self.J
        Mm[2:, 2:] = blk
        return Mm

    def _muscle_lengths(self, psi_act: Array) -> Array:
        """Muscle lengths L_m (mm), left then right, at the active joints (§3.3, Eqs. 7-8);
        ``psi_act`` (..., n_act) -> (..., 2 n_act)."""
        ps = 0.5 * psi_act
        c2, s2 = np.cos(ps), np.sin(ps)
        tws = self.two_w_h[self._j0:] * s2
        base = c2 - 1.0
        return self._Lm0 * (1.0 + np.concatenate([base + tws, base - tws], axis=-1))

    def _moments(self, fL: Array, fR: Array, psi: Array, psid: Array,
                 ) -> tuple[Array, Array, Array]:
        """Muscle, damping and total joint moments (§1.3), any leading shape."""
        if self.exact:
            dR, dL, dRd, dLd, LR, LL = self.strains(psi, psid)
            M_mus = fL * LL - fR * LR
            M_damp = self.gam * (dLd * LL - dRd * LR)
            Mj = M_mus + self.k * (dL * LL - dR * LR) + M_damp
        else:   # study Eq. 11 (continuum: tension_h = 0)
            M_mus = (fL - fR) * self.w - self._tension_h * (fL + fR) * psi
            M_damp = self._damp_h * psid
            Mj = M_mus + self._EI_h * psi + M_damp
        return M_mus, M_damp, Mj

    def rhs(self, t: float, y: Array) -> Array:
        """dy/dt (§1.5 reduced equations, §1.3 joint moments, §3 muscles, §2 water).

        Same result as :meth:`rhs_reference`, with the matrix-vector products batched.
        """
        self.nfev += 1
        N, h, nq = self.N, self.h, self.nq
        p = self.p
        phi = y[2:nq]
        om = y[nq + 2:2 * nq]
        c, s = np.cos(phi), np.sin(phi)
        om2 = om * om
        B4 = self._buf4
        np.multiply(om, s, out=B4[0])
        np.multiply(om, c, out=B4[1])
        np.multiply(om2, c, out=B4[2])
        np.multiply(om2, s, out=B4[3])
        P4 = B4 @ self._hCT                       # (h/2) C (.)  for the 4 rows
        vx = y[nq] - P4[0]                        # link-centre velocities (§1.2)
        vy = y[nq + 1] + P4[1]
        psi = phi[1:] - phi[:-1]
        psid = om[1:] - om[:-1]
        # muscles (§3): forces at the active joints (a contiguous tail segment)
        j0 = self._j0
        caf = self.calcium.caf_value(t)
        n = self.n_act
        cA = self._cA2
        if self.hill:
            Lm = self._muscle_lengths(psi[j0:])                 # L then R (Eqs. 7-8)
            lc = y[self.i_lc:self.i_en]
            hl = mus.hill(Lm, lc, caf, p)
            P, vc = hl["P"], hl["vc"]
            f_act = cA * (P / p.P0_mN_mm2)
        else:
            f_act = cA * caf
        fL = self._fL
        fR = self._fR
        fL[j0:] = f_act[:n]
        fR[j0:] = f_act[n:]
        M_mus, M_damp, Mj = self._moments(fL, fR, psi, psid)
        dM = np.empty(N)
        dM[0] = Mj[0]
        np.subtract(Mj[1:], Mj[:-1], out=dM[1:-1])
        dM[-1] = -Mj[-1]
        m = self.m
        # g = h W - m alpha, alpha = -(h/2) C (om^2 tau)
        G2 = self._buf2
        if self.fluid:
            Wx, Wy = taylor_force(vx, vy, c, s, self.radius, p.rho_f_kg_m3, p.mu_f_Pa_s,
                                  p.C_D, p.C_T, p.vn_eps_m_s)
            P_fluid = h * float(Wx @ vx + Wy @ vy)
            np.multiply(h, Wx, out=G2[0])
            np.multiply(h, Wy, out=G2[1])
            G2[0] += m * P4[2]
            G2[1] += m * P4[3]
        else:
            P_fluid = 0.0
            np.multiply(m, P4[2], out=G2[0])
            np.multiply(m, P4[3], out=G2[1])
        CG = G2 @ self.C                          # (C^T g)
        R = np.empty(nq)
        R[0] = G2[0].sum()
        R[1] = G2[1].sum()
        R[2:] = 0.5 * h * (c * CG[1] - s * CG[0]) + dM
        # mass matrix (§1.5): (h^2/4) C^T diag(m) C o cos(phi_j - phi_k) + J, couplings m^T B
        Mm = self._Mbuf
        blk = Mm[2:, 2:]
        np.multiply.outer(c, c, out=blk)
        blk += np.multiply.outer(s, s)
        blk *= self.Mc
        blk[self._diagN] += self.J
        Mm[0, 0] = Mm[1, 1] = self.M_tot
        Mm[0, 1] = Mm[1, 0] = 0.0
        Mm[0, 2:] = -0.5 * h * self.Ctm * s
        Mm[1, 2:] = 0.5 * h * self.Ctm * c
        Mm[2:, 0] = Mm[0, 2:]
        Mm[2:, 1] = Mm[1, 2:]
        _, acc, info = lapack.dposv(Mm, R, lower=0, overwrite_a=1, overwrite_b=1)
        if info != 0 or not np.all(np.isfinite(acc)):
            raise ChainBlowUp(f"mass-matrix solve failed at t = {t:.6g} s (info {info})")
        dy = np.empty_like(y)
        dy[:nq] = y[nq:2 * nq]
        dy[nq:2 * nq] = acc
        if self.hill:
            dy[self.i_lc:self.i_en] = vc
        dy[self.i_en] = -float(M_mus @ psid)      # muscle power into the body
        dy[self.i_en + 1] = -P_fluid              # power dissipated into the water
        dy[self.i_en + 2] = float(M_damp @ psid)  # power dissipated by body viscosity
        return dy

    def rhs_stages(self, t: Array, Y: Array) -> Array:
        """dy/dt at several states at once: ``t`` (k,), ``Y`` (k, n_state) -> (k, n_state).

        The same equations as :meth:`rhs` (tested equal), batched over the k states so that an
        implicit Runge-Kutta stepper evaluates all its stages in one call.
        """
        self.nfev += Y.shape[0]
        N, h, nq = self.N, self.h, self.nq
        p = self.p
        k = Y.shape[0]
        phi = Y[:, 2:nq]
        om = Y[:, nq + 2:2 * nq]
        c, s = np.cos(phi), np.sin(phi)
        om2 = om * om
        B4 = np.empty((4, k, N))
        np.multiply(om, s, out=B4[0])
        np.multiply(om, c, out=B4[1])
        np.multiply(om2, c, out=B4[2])
        np.multiply(om2, s, out=B4[3])
        P4 = B4 @ self._hCT                       # (h/2) C (.)  (§1.2)
        vx = Y[:, nq:nq + 1] - P4[0]              # link-centre velocities (k, N)
        vy = Y[:, nq + 1:nq + 2] + P4[1]
        psi = phi[:, 1:] - phi[:, :-1]
        psid = om[:, 1:] - om[:, :-1]
        j0 = self._j0
        caf = np.broadcast_to(self.calcium.caf_value(t), (k, 2 * self.n_act))
        n = self.n_act
        if self.hill:
            Lm = self._muscle_lengths(psi[:, j0:])              # L then R (Eqs. 7-8)
            lc = Y[:, self.i_lc:self.i_en]
            hl = mus.hill(Lm, lc, caf, p)
            P, vc = hl["P"], hl["vc"]
            f_act = self._cA2 * (P / p.P0_mN_mm2)  # §3.4
        else:
            f_act = self._cA2 * caf
        fL = np.zeros((k, N - 1))
        fR = np.zeros((k, N - 1))
        fL[:, j0:] = f_act[:, :n]
        fR[:, j0:] = f_act[:, n:]
        M_mus, M_damp, Mj = self._moments(fL, fR, psi, psid)
        dM = np.empty((k, N))
        dM[:, 0] = Mj[:, 0]
        np.subtract(Mj[:, 1:], Mj[:, :-1], out=dM[:, 1:-1])
        dM[:, -1] = -Mj[:, -1]
        m = self.m
        G2 = np.empty((2, k, N))                  # g = h W - m alpha
        if self.fluid:
            Wx, Wy = taylor_force(vx, vy, c, s, self.radius, p.rho_f_kg_m3, p.mu_f_Pa_s,
                                  p.C_D, p.C_T, p.vn_eps_m_s)
            P_fluid = h * (np.einsum("ij,ij->i", Wx, vx) + np.einsum("ij,ij->i", Wy, vy))
            np.multiply(h, Wx, out=G2[0])
            np.multiply(h, Wy, out=G2[1])
            G2[0] += m * P4[2]
            G2[1] += m * P4[3]
        else:
            P_fluid = np.zeros(k)
            np.multiply(m, P4[2], out=G2[0])
            np.multiply(m, P4[3], out=G2[1])
        CG = G2 @ self.C                          # C^T g, (2, k, N)
        R = np.empty((k, nq))
        R[:, 0] = G2[0].sum(axis=1)
        R[:, 1] = G2[1].sum(axis=1)
        R[:, 2:] = 0.5 * h * (c * CG[1] - s * CG[0]) + dM
        # mass matrix (§1.5), one per state
        Mm = np.empty((k, nq, nq))
        blk = Mm[:, 2:, 2:]
        np.multiply(c[:, :, None], c[:, None, :], out=blk)
        blk += s[:, :, None] * s[:, None, :]
        blk *= self.Mc
        blk[:, self._diagN[0], self._diagN[1]] += self.J
        Mm[:, 0, 0] = Mm[:, 1, 1] = self.M_tot
        Mm[:, 0, 1] = Mm[:, 1, 0] = 0.0
        Mm[:, 0, 2:] = Mm[:, 2:, 0] = -0.5 * h * self.Ctm * s
        Mm[:, 1, 2:] = Mm[:, 2:, 1] = 0.5 * h * self.Ctm * c
        acc = np.empty((k, nq))
        for i in range(k):      # Cholesky solves: small k (stages), cheaper than a batched LU
            _, acc[i], info = lapack.dposv(Mm[i], R[i], lower=0, overwrite_a=1, overwrite_b=1)
            if info != 0:
                raise ChainBlowUp(f"mass-matrix solve failed at t = {t[i]:.6g} s (info {info})")
        if not np.all(np.isfinite(acc)):
            raise ChainBlowUp(f"state not finite at t = {t[0]:.6g} s")
        dy = np.empty_like(Y)
        dy[:, :nq] = Y[:, nq:2 * nq]
        dy[:, nq:2 * nq] = acc
        if self.hill:
            dy[:, self.i_lc:self.i_en] = vc
        dy[:, self.i_en] = -np.einsum("ij,ij->i", M_mus, psid)   # muscle power into the body
        dy[:, self.i_en + 1] = -P_fluid                            # power into the water
        dy[:, self.i_en + 2] = np.einsum("ij,ij->i", M_damp, psid)  # viscous dissipation
        return dy

    def rhs_reference(self, t: float, y: Array) -> Array:
        """Readable right-hand side built from :meth:`joint_terms` (tests compare :meth:`rhs`)."""
        N, h = self.N, self.h
        nq = self.nq
        q, qd = y[:nq], y[nq:2 * nq]
        phi, om = q[2:], qd[2:]
        c, s = np.cos(phi), np.sin(phi)
        CT = self.C.T
        # link-centre velocities
        vx = qd[0] - 0.5 * h * ((om * s) @ CT)
        vy = qd[1] + 0.5 * h * ((om * c) @ CT)
        # centripetal part of the accelerations: alpha = -h/2 C (om^2 tau)
        om2 = om * om
        ax = -0.5 * h * ((om2 * c) @ CT)
        ay = -0.5 * h * ((om2 * s) @ CT)
        if self.fluid:
            p = self.p
            Wx, Wy = taylor_force(vx, vy, c, s, self.radius, p.rho_f_kg_m3, p.mu_f_Pa_s,
                                  p.C_D, p.C_T, p.vn_eps_m_s)
            P_fluid = h * float(Wx @ vx + Wy @ vy)
        else:
            Wx = Wy = np.zeros(N)
            P_fluid = 0.0
        lc = y[self.i_lc:self.i_en]
        jt = self.joint_terms(t, q, qd, lc)
        Mj = jt["M_mus"] + jt["M_el"] + jt["M_damp"]
        dM = np.empty(N)
        dM[0] = Mj[0]
        dM[1:-1] = Mj[1:] - Mj[:-1]
        dM[-1] = -Mj[-1]
        gx = h * Wx - self.m * ax
        gy = h * Wy - self.m * ay
        R = np.empty(nq)
        R[0] = gx.sum()
        R[1] = gy.sum()
        R[2:] = 0.5 * h * (-s * (gx @ self.C) + c * (gy @ self.C)) + dM
        Mm = self.mass_matrix(phi)
        _, acc, info = lapack.dposv(Mm, R, lower=0, overwrite_a=1, overwrite_b=0)
        if info != 0 or not np.all(np.isfinite(acc)):
            raise ChainBlowUp(f"mass-matrix solve failed at t = {t:.6g} s (info {info})")
        dy = np.empty_like(y)
        dy[:nq] = qd
        dy[nq:2 * nq] = acc
        psid = jt["psid"]
        if self.hill:
            dy[self.i_lc:self.i_en] = jt["vc"]
        P_mus = -float(jt["M_mus"] @ psid)
        P_damp = float(jt["M_damp"] @ psid)
        dy[self.i_en] = P_mus                     # muscle work done on the body
        dy[self.i_en + 1] = -P_fluid              # energy dissipated into the water
        dy[self.i_en + 2] = P_damp                # energy dissipated by body viscosity
        return dy

    # ---- structured Jacobian ------------------------------------------------------------------
    def joint_derivatives(self, t: float | Array, Y: Array) -> dict[str, Array]:
        """The stiff, muscle-regime-dependent Jacobian entries at k states (batched).

        ``t`` (k,) and ``Y`` (k, n_state) -> arrays with a leading axis k:
        ``dM_dpsi`` (k, N-1): d(joint moment)/d(psi) (springs and muscles);
        ``dMj_dlc`` (k, 2 n_act): d(moment at the muscle's joint)/d(l_c);
        ``dvc_dpsi``, ``dvc_dlc`` (k, 2 n_act): derivatives of the CE velocity (Hill only).
        Joint-space derivatives: :meth:`jac` and :class:`StageNewton` scatter them.
        """
        N, h, nq = self.N, self.h, self.nq
        p = self.p
        t = np.atleast_1d(np.asarray(t, dtype=float))
        Y = np.atleast_2d(Y)
        phi = Y[:, 2:nq]
        psi = phi[:, 1:] - phi[:, :-1]
        psid = Y[:, nq + 3:2 * nq] - Y[:, nq + 2:2 * nq - 1]
        dR, dL, _dRd, _dLd, LR, LL = self.strains(psi, psid)
        act = self.active
        n = self.n_act
        k = Y.shape[0]
        fL = np.zeros((k, N - 1))
        fR = np.zeros((k, N - 1))
        cA = self.force_scale * self.area_act
        dfL_dD = np.zeros((k, N - 1))
        dfR_dD = np.zeros((k, N - 1))
        out: dict[str, Array] = {}
        caf = np.broadcast_to(self.calcium.caf_value(t), (k, 2 * n))
        if self.hill:
            lc = Y[:, self.i_lc:self.i_en]
            Lm = p.Lm0_mm * (1.0 + np.concatenate([dL[:, act], dR[:, act]], axis=1))
            hl = mus.hill(Lm, lc, caf, p, derivatives=True)
            chi = hl["P"] / p.P0_mN_mm2
            dP_dDelta = hl["dP_dLm"] * p.Lm0_mm
            fL[:, act], fR[:, act] = cA * chi[:, :n], cA * chi[:, n:]
            dchi_dD = dP_dDelta / p.P0_mN_mm2
            dfL_dD[:, act], dfR_dD[:, act] = cA * dchi_dD[:, :n], cA * dchi_dD[:, n:]
            dchi_dlc = hl["dP_dlc"] / p.P0_mN_mm2
        else:
            fL[:, act], fR[:, act] = cA * caf[:, :n], cA * caf[:, n:]
        dDL_dpsi = LL / h
        dDR_dpsi = -LR / h
        if self.exact:
            c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
            dLR = -0.5 * self.w * s2 + 0.25 * h * c2
            dLL = -0.5 * self.w * s2 - 0.25 * h * c2
            GL = fL + self.k * dL
            GR = fR + self.k * dR
            out["dM_dpsi"] = ((self.k * dDL_dpsi + dfL_dD * dDL_dpsi) * LL + GL * dLL
                              - (self.k * dDR_dpsi + dfR_dD * dDR_dpsi) * LR - GR * dLR)
            out["dM_dpsid"] = self.gam * (LL**2 + LR**2) / h
            dM_dfL, dM_dfR = LL, -LR
        else:   # study Eq. 11 (continuum: tension_h = 0)
            th = self._tension_h
            dM_dfL = self.w - th * psi
            dM_dfR = -self.w - th * psi
            out["dM_dpsi"] = (self.EI / h - th * (fL + fR)
                              + dM_dfL * dfL_dD * dDL_dpsi + dM_dfR * dfR_dD * dDR_dpsi)
            out["dM_dpsid"] = np.broadcast_to(self.damp / h, (k, N - 1))
        if self.hill:
            out["dMj_dlc"] = np.concatenate([dM_dfL[:, act] * cA * dchi_dlc[:, :n],
                                             dM_dfR[:, act] * cA * dchi_dlc[:, n:]], axis=1)
            out["dvc_dlc"] = hl["dvc_dlc"]
            out["dvc_dpsi"] = hl["dvc_dP"] * dP_dDelta * np.concatenate(
                [dDL_dpsi[:, act], dDR_dpsi[:, act]], axis=1)
        return out

    def jac(self, t: float, y: Array) -> Array:
        """Jacobian of :meth:`rhs` keeping the stiff couplings exactly (docs/model-choices.md).

        Kept: d(qdot)/dqdot = I; the joint spring, dashpot and muscle-force terms of the
        generalised forces (tridiagonal in the link angles), premultiplied by M(q)^-1; the water
        forces' velocity derivatives; the CE equations d(v_c)/d(psi, l_c). Dropped (non-stiff,
        rates << 1/step): the dependence of M(q) on q, the centripetal terms, the water forces'
        angle derivatives. A simplified Newton iteration only needs an approximate Jacobian;
        accuracy is controlled by the error estimate.
        """
        return self._jac_and_MD(t, y)[0]

    def _jac_and_MD(self, t: float, y: Array) -> tuple[Array, Array]:
        """:meth:`jac` and M(q)^-1 D^T (nq, N-1), which :class:`StageNewton` keeps."""
        nq = self.nq
        q, qd = y[:nq], y[nq:2 * nq]
        phi, om = q[2:], qd[2:]
        d = self.joint_derivatives(t, y)
        Mphi, Minv = self.inverse_mass(phi, t)
        MD = Mphi[:, 1:] - Mphi[:, :-1]                           # M^-1 D^T, (nq, N-1)
        Jm = np.zeros((self.n_state, self.n_state))
        Jm[:nq, nq:2 * nq] = np.eye(nq)
        # d(Delta M)/d(phi) = -D^T diag(dM/dpsi) D,  psi = D phi
        Jm[nq:2 * nq, 2:nq] = -_scatter_D(MD * d["dM_dpsi"][0])
        Jm[nq:2 * nq, nq + 2:2 * nq] = -_scatter_D(MD * d["dM_dpsid"][0])
        if self.fluid:
            Jm[nq:2 * nq, nq:2 * nq] += Minv @ self._fluid_dR_dqd(phi, om, qd)
        if self.hill:
            jidx = np.concatenate([self.active, self.active])
            cols = np.arange(self.i_lc, self.i_en)
            Jm[nq:2 * nq, cols] = -MD[:, jidx] * d["dMj_dlc"][0]
            Jm[cols, cols] = d["dvc_dlc"][0]
            dv_dpsi = d["dvc_dpsi"][0]
            Jm[cols, 2 + jidx] = -dv_dpsi                       # psi_j = phi_{j+1} - phi_j
            Jm[cols, 3 + jidx] = dv_dpsi
        return Jm, MD

    def inverse_mass(self, phi: Array, t: float = float("nan")) -> tuple[Array, Array]:
        """M(q)^-1 (nq, nq) and its angle columns M^-1[:, 2:] (Cholesky inverse)."""
        Mm = self.mass_matrix(phi)
        c_fac, info = lapack.dpotrf(Mm, lower=0)
        Minv, info2 = lapack.dpotri(c_fac, lower=0)
        if info != 0 or info2 != 0:
            raise ChainBlowUp(f"mass matrix not positive definite at t = {t:.6g} s")
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        return Minv[:, 2:], Minv

    def _fluid_dR_dqd(self, phi: Array, om: Array, qd: Array) -> Array:
        """d R / d qdot of the water forces (nq x nq): sum_i h G_i^T (dW_i/dv_i) G_i (§2)."""
        p, h, N = self.p, self.h, self.N
        c, s = np.cos(phi), np.sin(phi)
        vx = qd[0] - 0.5 * h * ((om * s) @ self.C.T)
        vy = qd[1] + 0.5 * h * ((om * c) @ self.C.T)
        v_t = vx * c + vy * s
        v_n = -vx * s + vy * c
        r = self.radius
        eps = max(p.vn_eps_m_s, 1e-9)                 # keep the derivative finite at v_n = 0
        a = np.sqrt(v_n * v_n + eps * eps)
        root = np.sqrt(p.rho_f_kg_m3 * r * p.mu_f_Pa_s * a)
        da = v_n / a                                   # d|v_n|/dv_n
        dFn_dvn = (p.C_D * p.rho_f_kg_m3 * r * (a + da * v_n)
                   + np.sqrt(8.0) * root * (1.0 + 0.5 * da * v_n / a))
        dFt_dvt = p.C_T * np.sqrt(2.0) * root
        dFt_dvn = p.C_T * np.sqrt(2.0) * root * 0.5 * da / a * v_t
        # dW/dv = -(dFn/dvn) n n^T - (dFt/dvt) tau tau^T - (dFt/dvn) tau n^T
        nx, ny, tx, ty = -s, c, c, s
        Wxx = -(dFn_dvn * nx * nx + dFt_dvt * tx * tx + dFt_dvn * tx * nx)
        Wxy = -(dFn_dvn * nx * ny + dFt_dvt * tx * ty + dFt_dvn * tx * ny)
        Wyx = -(dFn_dvn * ny * nx + dFt_dvt * ty * tx + dFt_dvn * ty * nx)
        Wyy = -(dFn_dvn * ny * ny + dFt_dvt * ty * ty + dFt_dvn * ty * ny)
        Gx = np.zeros((N, self.nq))
        Gy = np.zeros((N, self.nq))
        Gx[:, 0] = 1.0
        Gy[:, 1] = 1.0
        Gx[:, 2:] = -0.5 * h * self.C * s[None, :]
        Gy[:, 2:] = 0.5 * h * self.C * c[None, :]
        return h * (Gx.T @ (Wxx[:, None] * Gx + Wxy[:, None] * Gy)
                    + Gy.T @ (Wyx[:, None] * Gx + Wyy[:, None] * Gy))

    def factor(self, W: Array) -> StructuredLU:
        """Factorise W = c I - J (real or complex) for J of the structure :meth:`jac` returns."""
        return StructuredLU(W, self.nq, self.i_lc, self.i_en)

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


class StructuredLU:
    """Solve W x = r for W = c I - J with the block structure of :meth:`Chain.jac`.

    Blocks (q, v = qdot, l = CE lengths, e = energy quadratures)::

        [ cI    -I     0     0 ]
        [ W_vq  W_vv   W_vl  0 ]
        [ W_lq  0      W_ll  0 ]     (W_ll diagonal)
        [ 0     0      0     cI]

    (BDF's I - c J has a, -beta = 1, -c in the first block row.)
    Eliminating x_v = (a x_q - r_q)/beta and x_l = W_ll^-1 (r_l - W_lq x_q) leaves one dense
    (N+2) x (N+2) system S x_q = ..., S = W_vq + (a/beta) W_vv - W_vl W_ll^-1 W_lq, instead of an LU of
    the full (2N+4+n_l+3)-sized matrix.
    """

    def __init__(self, W: Array, nq: int, i_lc: int, i_en: int) -> None:
        self.nq, self.i_lc, self.i_en = nq, i_lc, i_en
        # row q reads a x_q - beta x_v = r_q (a = c, beta = 1 for c I - J; a = 1, beta = c for
        # BDF's I - c J)
        a, beta = W[0, 0], -W[0, nq]
        self.a, self.beta = a, beta
        v = slice(nq, 2 * nq)
        lsl = slice(i_lc, i_en)
        self.W_vv = W[v, v] / beta
        S = W[v, :nq] + a * self.W_vv
        if i_en > i_lc:
            self.W_vl = W[v, lsl]
            self.W_lq = W[lsl, :nq]
            self.w_ll = np.diagonal(W[lsl, lsl]).copy()
            S = S - (self.W_vl / self.w_ll[None, :]) @ self.W_lq
        self.lu = lu_factor(S, check_finite=False)

    def solve(self, r: Array) -> Array:
        nq, i_lc, i_en = self.nq, self.i_lc, self.i_en
        r_q, r_v = r[:nq], r[nq:2 * nq]
        rhs = r_v + self.W_vv @ r_q
        has_l = i_en > i_lc
        if has_l:
            r_l = r[i_lc:i_en]
            rhs = rhs - self.W_vl @ (r_l / self.w_ll)
        x = np.empty_like(r, dtype=np.result_type(r, self.W_vv))
        x_q = lu_solve(self.lu, rhs, check_finite=False)
        x[:nq] = x_q
        x[nq:2 * nq] = (self.a * x_q - r_q) / self.beta
        if has_l:
            x[i_lc:i_en] = (r_l - self.W_lq @ x_q) / self.w_ll
        x[i_en:] = r[i_en:] / self.a
        return x


class FrozenJacobian:
    """Jacobian of :meth:`Chain.jac` plus the parts :class:`StageNewton` keeps frozen."""

    def __init__(self, dense: Array, MD: Array, J_vv: Array) -> None:
        self.dense, self.MD, self.J_vv = dense, MD, J_vv


class StageNewton:
    """Newton linear algebra for Radau IIA with the muscle terms exact per stage and iteration.

    The Newton matrix of the collocation system, scaled by (h A)^-1, is
    ``(h A)^-1 (x) I - blockdiag(J_1, J_2, J_3)`` with J_i the Jacobian at stage i. The muscle
    terms of J_i (joint stiffness dM/dpsi, dM/dl_c, the CE rows) switch with the Hill regime
    (SE slack/taut, force-velocity branch and cap) within milliseconds, so they are rebuilt at
    every stage from the current iterate (:meth:`Chain.joint_derivatives`); M(q)^-1, the
    dashpots and the water terms are frozen at the last Jacobian evaluation. Eliminating the
    velocities (dv = (hA)^-1 dq - R_q) and the CE lengths (per muscle a 3x3 system over the
    stages) leaves one dense (3 (N+2))^2 system in the coordinate increments.
    """

    per_iteration = True

    def __init__(self, chain: Chain) -> None:
        self.chain = chain
        self.nlu = 0

    def jac(self, t: float, y: Array) -> FrozenJacobian:
        ch = self.chain
        nq = ch.nq
        dense, MD = ch._jac_and_MD(t, y)
        return FrozenJacobian(dense, MD, dense[nq:2 * nq, nq:2 * nq])

    def error_lu(self, J: FrozenJacobian, c: float) -> StructuredLU:
        self.nlu += 1
        return self.chain.factor(c * np.eye(J.dense.shape[0]) - J.dense)

    def stage_system(self, J: FrozenJacobian, h: float, t: Array, Y: Array) -> _StageSystem:
        self.nlu += 1
        return _StageSystem(self.chain, J, h, t, Y)


class _StageSystem:
    def __init__(self, ch: Chain, J: FrozenJacobian, h: float, t: Array, Y: Array) -> None:
        nq, N = ch.nq, ch.N
        self.ch, self.J = ch, J
        Ah = A_INV / h                                            # (h A)^-1
        self.Ah, self.hA = Ah, h * A
        d = ch.joint_derivatives(t, Y)
        cdiag = np.zeros((3, 3, N - 1))
        cdiag[np.arange(3), np.arange(3)] = d["dM_dpsi"]
        if ch.hill:
            n = ch.n_act
            # per muscle m: K_m = ((hA)^-1 - diag_i(dvc/dlc at stage i))^-1
            Km = np.broadcast_to(Ah, (2 * n, 3, 3)).copy()
            Km[:, np.arange(3), np.arange(3)] -= d["dvc_dlc"].T
            self.K = np.linalg.inv(Km)                            # (2n, 3, 3)
            self.e, self.g = d["dMj_dlc"], d["dvc_dpsi"]          # (3, 2n)
            w = self.e[:, None, :] * np.moveaxis(self.K, 0, -1) * self.g[None, :, :]  # (3,3,2n)
            cdiag[:, :, ch.active] += w[..., :n] + w[..., n:]
        # S_ij = (Ah Ah)_ij I - Ah_ij J_vv + M^-1 D^T diag(c_ij) D  (coordinates q, 3 stages)
        S = -Ah[:, :, None, None] * J.J_vv                        # (3, 3, nq, nq)
        S[:, :, np.arange(nq), np.arange(nq)] += (Ah @ Ah)[:, :, None]
        S[..., 2:] += _scatter_D(J.MD * cdiag[:, :, None, :])
        S = S.transpose(0, 2, 1, 3)
        self.lu = lu_factor(S.reshape(3 * nq, 3 * nq), check_finite=False)

    def _scatter_muscles(self, x: Array) -> Array:
        """Sum left and right muscle values (..., 2n) onto the joints (..., N-1)."""
        ch = self.ch
        out = np.zeros((*x.shape[:-1], ch.N - 1))
        n = ch.n_act
        out[..., ch.active] = x[..., :n] + x[..., n:]
        return out

    def solve(self, R: Array) -> Array:
        ch, J, Ah = self.ch, self.J, self.Ah
        nq = ch.nq
        R_q, R_v = R[:, :nq], R[:, nq:2 * nq]
        rhs = R_v + Ah @ R_q - R_q @ J.J_vv.T
        if ch.hill:
            R_l = R[:, ch.i_lc:ch.i_en]
            KR = np.einsum("mij,jm->im", self.K, R_l)             # sum_j K_ij R_l,j
            rhs = rhs - self._scatter_muscles(self.e * KR) @ J.MD.T
        X = lu_solve(self.lu, rhs.reshape(-1), check_finite=False).reshape(3, nq)
        dZ = np.empty_like(R)
        dZ[:, :nq] = X
        dZ[:, nq:2 * nq] = Ah @ X - R_q
        if ch.hill:
            dpsi = X[:, 3:] - X[:, 2:-1]
            jidx = np.concatenate([ch.active, ch.active])
            u = R_l + self.g * dpsi[:, jidx]
            dZ[:, ch.i_lc:ch.i_en] = np.einsum("mij,jm->im", self.K, u)
        dZ[:, ch.i_en:] = self.hA @ R[:, ch.i_en:]
        return dZ
