"""The chain's Newton linear algebra for the Radau IIA solver (docs/model.md §4.2).

:class:`StageNewton` is the chain's implementation of the solver's
:class:`eelpipe.solver.radau.NewtonAlgebra`: it knows the block structure of the chain's
Jacobian (:class:`eelpipe.model.chain.ChainEnsemble`), the solver knows nothing of the model.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..util.linalg import lu_factor_each, lu_solve_each
from .chain import ChainEnsemble, add_scatter_D

Array = NDArray[np.float64]

#: cases per chunk of the stage systems' assembly and LU (StageNewton.stage_system): 8 cases'
#: (3 nq)^2 systems (N = 40: 1 MB) stay in the cache between the two; the whole batch at once
#: (e.g. 54 cases, 7 MB) took 1.4x as long on the 2-core test machine (2026-12-20)
STAGE_CHUNK = 8


class StageNewton:
    """Newton linear algebra of Radau IIA for the chain
    (:class:`eelpipe.model.chain.ChainEnsemble`), with the muscle terms exact per stage.

    The Newton matrix of the collocation system, scaled by (h A)^-1, is
    ``(h A)^-1 (x) I - blockdiag(J_1, J_2, J_3)`` with J_i the Jacobian at stage i. The muscle
    terms of J_i (joint stiffness dM/dpsi, dM/dl_c, the CE rows) switch with the Hill regime
    (SE slack/taut, force-velocity branch and cap) within milliseconds, so they are rebuilt at
    every stage from the current iterate (``joint_derivatives``); M(q)^-1, the dashpots and the
    water terms are frozen at the last Jacobian evaluation. Eliminating the velocities
    (dv = (hA)^-1 dq - R_q) and the CE lengths (per muscle a 3x3 system over the stages) leaves
    one dense (3 (N+2))^2 system in the coordinate increments per case.

    The error estimate's matrix c I - J (c = MU_REAL/h, the solver's real eigenvalue of (hA)^-1)
    is eliminated the same way, to one (N+2)^2 system: with x_v = c x_q - r_q and
    x_l = (r_l - W_lq x_q)/w_ll, S = -J_vq + c (c I - J_vv) - W_vl W_ll^-1 W_lq.
    """

    def __init__(self, model: ChainEnsemble) -> None:
        self.model = model
        self.nq, self.N = model.nq, model.N
        self.i_lc, self.i_en = model.i_lc, model.i_en
        self.hill = model.hill
        self.active = model.active
        self.n_act = model.n_act
        self.jidx = np.concatenate([model.active, model.active])

    def jacobian(self, t: Array, y: Array, idx: Array) -> dict[str, Array]:
        return self.model.jacobian(t, y, idx)

    def _joints(self, x: Array) -> Array:
        """Sum left and right muscle values (..., 2n) onto the joints (..., N-1)."""
        out = np.zeros((*x.shape[:-1], self.N - 1))
        n = self.n_act
        out[..., self.active] = x[..., :n] + x[..., n:]
        return out

    # ---- c I - J (error estimate) ----------------------------------------------------------------
    def error_system(self, J: dict[str, Array], c: Array) -> dict[str, Any]:
        """Factor c I - J for k cases (J parts (k, ...), c (k,))."""
        nq = self.nq
        cc = c[:, None, None]
        W_vv = -J["J_vv"].copy()
        W_vv[:, np.arange(nq), np.arange(nq)] += c[:, None]
        S = cc * W_vv
        add_scatter_D(S[:, :, 2:], J["MD"] * J["dM_dpsi"][:, None, :])
        out: dict[str, Any] = {"c": c, "W_vv": W_vv}
        if self.hill:
            W_vl = J["MD"][:, :, self.jidx] * J["dMj_dlc"][:, None, :]     # -J_vl
            w_ll = c[:, None] - J["dvc_dlc"]
            X = self._joints(W_vl / w_ll[:, None, :] * J["dvc_dpsi"][:, None, :])
            add_scatter_D(S[:, :, 2:], X)
            out.update({"W_vl": W_vl, "w_ll": w_ll, "g": J["dvc_dpsi"]})
        out["lu"] = lu_factor_each(S)
        return out

    def error_solve(self, s: dict[str, Any], r: Array) -> Array:
        nq, i_lc, i_en = self.nq, self.i_lc, self.i_en
        r_q, r_v = r[:, :nq], r[:, nq:2 * nq]
        rhs = r_v + (s["W_vv"] @ r_q[:, :, None])[:, :, 0]
        if self.hill:
            r_l = r[:, i_lc:i_en]
            rhs = rhs - (s["W_vl"] @ (r_l / s["w_ll"])[:, :, None])[:, :, 0]
        x = np.empty_like(r)
        x_q = lu_solve_each(s["lu"], rhs)
        c = s["c"][:, None]
        x[:, :nq] = x_q
        x[:, nq:2 * nq] = c * x_q - r_q
        if self.hill:
            dpsi = x_q[:, 3:] - x_q[:, 2:-1]
            # (W_lq x_q)_m = -dvc/dpsi_m dpsi_j(m)
            x[:, i_lc:i_en] = (r_l + s["g"] * dpsi[:, self.jidx]) / s["w_ll"]
        x[:, i_en:] = r[:, i_en:] / c
        return x

    # ---- the stage system ------------------------------------------------------------------------
    def stage_system(self, J: dict[str, Array], Ah: Array, hA: Array, t: Array, Y: Array,
                     idx: Array) -> dict[str, Any]:
        N = self.N
        n_batch = Ah.shape[0]                                         # Ah: (h A)^-1, (k, 3, 3)
        d = self.model.joint_derivatives(t, Y, idx)
        cdiag = np.zeros((n_batch, 3, 3, N - 1))
        i3 = np.arange(3)
        cdiag[:, i3, i3] = d["dM_dpsi"]
        out: dict[str, Any] = {"Ah": Ah, "hA": hA, "MD": J["MD"],
                               "J_vv": J["J_vv"]}
        if self.hill:
            n = self.n_act
            # per muscle m: K_m = ((hA)^-1 - diag_i(dvc/dlc at stage i))^-1
            Km = np.broadcast_to(Ah[:, None], (n_batch, 2 * n, 3, 3)).copy()
            Km[:, :, i3, i3] -= d["dvc_dlc"].transpose(0, 2, 1)
            Kinv = np.linalg.inv(Km)                                  # (k, 2n, 3, 3)
            e, g = d["dMj_dlc"], d["dvc_dpsi"]                        # (k, 3, 2n)
            w = e[:, :, None, :] * np.moveaxis(Kinv, 1, -1) * g[:, None, :, :]   # (k,3,3,2n)
            cdiag[..., self.active] += w[..., :n] + w[..., n:]
            out.update({"K": Kinv, "e": e, "g": g})
        # the (3 nq)^2 systems, a few cases at a time: each chunk's matrices stay in the cache
        # from their assembly to their LU (one case's numbers do not depend on its chunk)
        out["lu"] = []
        for a in range(0, n_batch, STAGE_CHUNK):
            sl = slice(a, a + STAGE_CHUNK)
            out["lu"] += self._stage_lu(Ah[sl], J["J_vv"][sl], J["MD"][sl], cdiag[sl])
        return out

    def _stage_lu(self, Ah: Array, J_vv: Array, MD: Array, cdiag: Array,
                  ) -> list[tuple[Array, Array]]:
        """LU factors of the stage systems of k cases: ``Ah`` (k, 3, 3), ``J_vv`` (k, nq, nq),
        ``MD`` (k, nq, N-1), ``cdiag`` (k, 3, 3, N-1) the joint stiffness terms per stage pair."""
        nq, n_batch = self.nq, Ah.shape[0]
        # S_ij = (Ah Ah)_ij I - Ah_ij J_vv + M^-1 D^T diag(c_ij) D  (coordinates q, 3 stages)
        # assembled in place in the layout of the LU, (k, 3 stages, nq, 3 stages, nq), through
        # the (k, i, j, nq, nq) view of it
        S = np.empty((n_batch, 3, nq, 3, nq))
        Sij = S.transpose(0, 1, 3, 2, 4)
        np.multiply(-Ah[:, :, :, None, None], J_vv[:, None, None], out=Sij)
        Sij[:, :, :, np.arange(nq), np.arange(nq)] += (Ah @ Ah)[:, :, :, None]
        add_scatter_D(Sij[..., 2:], MD[:, None, None] * cdiag[:, :, :, None, :])
        return lu_factor_each(S.reshape(n_batch, 3 * nq, 3 * nq))

    def stage_solve(self, s: dict[str, Any], R: Array) -> Array:
        nq, i_lc, i_en = self.nq, self.i_lc, self.i_en
        Ah = s["Ah"]
        n_batch = R.shape[0]
        R_q, R_v = R[:, :, :nq], R[:, :, nq:2 * nq]
        rhs = R_v + Ah @ R_q - R_q @ s["J_vv"].transpose(0, 2, 1)
        if self.hill:
            R_l = R[:, :, i_lc:i_en]
            KR = np.einsum("kmij,kjm->kim", s["K"], R_l)             # sum_j K_ij R_l,j
            rhs = rhs - self._joints(s["e"] * KR) @ s["MD"].transpose(0, 2, 1)
        X = lu_solve_each(s["lu"], rhs.reshape(n_batch, 3 * nq)).reshape(n_batch, 3, nq)
        dZ = np.empty_like(R)
        dZ[:, :, :nq] = X
        dZ[:, :, nq:2 * nq] = Ah @ X - R_q
        if self.hill:
            dpsi = X[:, :, 3:] - X[:, :, 2:-1]
            u = R_l + s["g"] * dpsi[:, :, self.jidx]
            dZ[:, :, i_lc:i_en] = np.einsum("kmij,kjm->kim", s["K"], u)
        dZ[:, :, i_en:] = s["hA"] @ R[:, :, i_en:]
        return dZ
