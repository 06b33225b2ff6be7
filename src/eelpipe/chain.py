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
from scipy.linalg import lapack

from . import muscle as mus
from .body import Body, make_body
from .fluid import taylor_force
from .params import ModelParams

Array = NDArray[np.float64]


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
        # muscles on joints with s_j >= s_a (small tolerance: the joint at exactly 0.1 L is active)
        self.active = np.nonzero(b.s_joint >= p.s_active_L * p.length_m - 1e-9 * h)[0]
        self.n_act = self.active.size
        self.area_act = b.area_joint[self.active]
        lag = mus.stimulus_phase_lag(b.s_joint[self.active], p)
        self.lag_L = lag
        self.lag_R = lag + 0.5
        self.calcium = mus.CalciumTable(np.concatenate([self.lag_L, self.lag_R]), p)
        self.hill = p.muscle_model == "hill"
        self.n_lc = 2 * self.n_act if self.hill else 0
        self.i_lc = 2 * self.nq
        self.i_en = self.i_lc + self.n_lc
        self.n_state = self.i_en + 3
        self.force_scale = p.D * p.sigma_ref_Pa                   # f = D sigma_ref a b chi (§3.4)
        self.exact = p.moment == "exact"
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
            M_mus = (fL - fR) * self.w - 0.25 * h * (fL + fR) * psi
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
            c2, s2 = np.cos(0.5 * psi[j0:]), np.sin(0.5 * psi[j0:])
            tw = self.two_w_h[j0:]
            base = c2 - 1.0
            Lm = self._Lm0 * (1.0 + np.concatenate([base + tw * s2, base - tw * s2]))  # L, R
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
        if self.exact:
            c2f, s2f = np.cos(0.5 * psi), np.sin(0.5 * psi)
            tw = self.two_w_h
            dR = c2f - 1.0 - tw * s2f
            dL = c2f - 1.0 + tw * s2f
            dRd = -0.5 * psid * (s2f + tw * c2f)
            dLd = -0.5 * psid * (s2f - tw * c2f)
            LR = self.w * c2f + 0.5 * h * s2f
            LL = self.w * c2f - 0.5 * h * s2f
            M_mus = fL * LL - fR * LR
            M_damp = self.gam * (dLd * LL - dRd * LR)
            Mj = M_mus + self.k * (dL * LL - dR * LR) + M_damp
        else:   # study Eq. 11
            M_mus = (fL - fR) * self.w - 0.25 * h * (fL + fR) * psi
            M_damp = self._damp_h * psid
            Mj = M_mus + self._EI_h * psi + M_damp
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
    def jac(self, t: float, y: Array) -> Array:
        """Jacobian of :meth:`rhs` keeping the stiff couplings exactly (docs/model-choices.md).

        Kept: d(qdot)/dqdot = I; the joint spring, dashpot and muscle-force terms of the
        generalised forces (tridiagonal in the link angles), premultiplied by M(q)^-1; the CE
        equations d(v_c)/d(psi, l_c). Dropped (non-stiff, rates << 1/step): the dependence of
        M(q) on q, the centripetal terms, the water forces. Radau's simplified Newton iteration
        only needs an approximate Jacobian; accuracy is controlled by the error estimate.
        """
        N, h, nq = self.N, self.h, self.nq
        p = self.p
        q, qd = y[:nq], y[nq:2 * nq]
        phi, om = q[2:], qd[2:]
        psi = phi[1:] - phi[:-1]
        psid = om[1:] - om[:-1]
        dR, dL, _dRd, _dLd, LR, LL = self.strains(psi, psid)
        act = self.active
        n = self.n_act
        lc = y[self.i_lc:self.i_en]
        caf, _ = self.calcium.caf(t)
        fL = np.zeros(N - 1)
        fR = np.zeros(N - 1)
        cA = self.force_scale * self.area_act
        # muscle force and its derivatives w.r.t. the strain Delta and l_c (Hill only)
        dfL_dD = np.zeros(N - 1)
        dfR_dD = np.zeros(N - 1)
        if self.hill:
            Lm = p.Lm0_mm * (1.0 + np.concatenate([dL[act], dR[act]]))
            hl = mus.hill(Lm, lc, caf, p, derivatives=True)
            P = hl["P"]
            chi = P / p.P0_mN_mm2
            dP_dDelta = hl["dP_dLm"] * p.Lm0_mm
            dP_dlc = hl["dP_dlc"]
            fL[act], fR[act] = cA * chi[:n], cA * chi[n:]
            dchi_dD = dP_dDelta / p.P0_mN_mm2
            dfL_dD[act], dfR_dD[act] = cA * dchi_dD[:n], cA * dchi_dD[n:]
            dchi_dlc = dP_dlc / p.P0_mN_mm2
        else:
            fL[act], fR[act] = cA * caf[:n], cA * caf[n:]
        dDL_dpsi = LL / h
        dDR_dpsi = -LR / h
        if self.exact:
            c2, s2 = np.cos(0.5 * psi), np.sin(0.5 * psi)
            dLR = -0.5 * self.w * s2 + 0.25 * h * c2
            dLL = -0.5 * self.w * s2 - 0.25 * h * c2
            GL = fL + self.k * dL
            GR = fR + self.k * dR
            dM_dpsi = ((self.k * dDL_dpsi + dfL_dD * dDL_dpsi) * LL + GL * dLL
                       - (self.k * dDR_dpsi + dfR_dD * dDR_dpsi) * LR - GR * dLR)
            dM_dpsid = self.gam * (LL**2 + LR**2) / h
            dM_dfL, dM_dfR = LL, -LR
        else:
            dM_dfL = self.w - 0.25 * h * psi
            dM_dfR = -self.w - 0.25 * h * psi
            dM_dpsi = (self.EI / h - 0.25 * h * (fL + fR)
                       + dM_dfL * dfL_dD * dDL_dpsi + dM_dfR * dfR_dD * dDR_dpsi)
            dM_dpsid = self.damp / h
        Mm = self.mass_matrix(phi)
        c_fac, info = lapack.dpotrf(Mm, lower=0)
        Minv, info2 = lapack.dpotri(c_fac, lower=0)
        if info != 0 or info2 != 0:
            raise ChainBlowUp(f"mass matrix not positive definite at t = {t:.6g} s")
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        Mphi = Minv[:, 2:]                                        # (nq, N)

        def tri(d: Array) -> Array:
            """-G diag(d) G^T: d(Delta M)/d(phi) for joint derivatives d (N-1)."""
            K = np.zeros((N, N))
            idx = np.arange(N - 1)
            K[idx, idx] -= d
            K[idx + 1, idx + 1] -= d
            K[idx, idx + 1] += d
            K[idx + 1, idx] += d
            return K

        Jm = np.zeros((self.n_state, self.n_state))
        Jm[:nq, nq:2 * nq] = np.eye(nq)
        Jm[nq:2 * nq, 2:nq] = Mphi @ tri(dM_dpsi)
        Jm[nq:2 * nq, nq + 2:2 * nq] = Mphi @ tri(dM_dpsid)
        if self.fluid:
            Jm[nq:2 * nq, nq:2 * nq] += Minv @ self._fluid_dR_dqd(phi, om, qd)
        if self.hill:
            # d(Delta M_i)/d l_c at joint j: G[i, j] dM_j/df dF/dl_c, G = +1 (i = j), -1 (i = j+1)
            dMj_dlc = np.concatenate([dM_dfL[act] * cA * dchi_dlc[:n],
                                      dM_dfR[act] * cA * dchi_dlc[n:]])
            jidx = np.concatenate([act, act])
            cols = np.arange(self.i_lc, self.i_en)
            Jm[nq:2 * nq, cols] = Mphi[:, jidx] * dMj_dlc - Mphi[:, jidx + 1] * dMj_dlc
            # CE rows: v_c(P, l_c, CaF)
            rows = cols
            Jm[rows, cols] = hl["dvc_dlc"]
            dv_dP = hl["dvc_dP"]
            dv_dpsi = dv_dP * dP_dDelta * np.concatenate([dDL_dpsi[act], dDR_dpsi[act]])
            # psi_j = phi_{j+1} - phi_j  ->  columns 2 + j (−) and 3 + j (+)
            Jm[rows, 2 + jidx] = -dv_dpsi
            Jm[rows, 3 + jidx] = dv_dpsi
        return Jm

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
        """min over joints of K_eff = 2kw^2 - h^2/4 (f_L + f_R) (N m^2); <= 0 means buckling."""
        jt = self.joint_terms(t, q, np.zeros_like(q), lc)
        return float(np.min(self.EI - 0.25 * self.h**2 * (jt["fL"] + jt["fR"])))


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
        from scipy.linalg import lu_factor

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
        from scipy.linalg import lu_solve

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
