"""Reference check: the package defaults reproduce what the model achieves at the study's baseline.

Baseline = E = 0.1 MPa, mu_b = 3 kPa s, f = 1 Hz, D = 0.01, N = 40 (the study's B1-B5; see
docs/model-choices.md). Only the baseline case is run here; no figure or sweep case.

* B1 (U = 0.60 BL/s), B4 (V = 1.05 BL/s, eta = 78.6 %) and B5 (zeta = 0.672) are checked on one
  full run with the real steady-state stop, against the values the calibrated model really
  achieves (``ACHIEVED``) within the tolerances of ``CI_TOLERANCES``, and against the study with
  the issue's aims (``AIM``): a target the model meets must stay met, and a target it misses
  (``MISSED``) is pinned as missed, so that a change that silently makes the fit worse *or*
  claims a better fit than the model has is noticed.
* B3 (N = 100 vs N = 40 within 0.1 %) compares the steady speeds of the two resolutions.

Result of calibration round 3 (MODEL_VERSION 8, docs/model-choices.md §8; the baseline is the
round-2 model's, the relative reading of D giving the same sigma_ref = 2 MPa there, with the
travelling index read in the body-line frame): U = 0.5860 BL/s (-2.3 %), V = V_curv = 1.0020 BL/s
(-4.6 %), eta = 79.2 % (+0.6 points), zeta = 0.663 (-0.009), N = 100 vs 40: +0.014 % --
B1, B3, B4 and B5 are met.

The bands on the model's own values (``CI_TOLERANCES``) are a few times the solver's
tolerance-level effect on them (measured, see there), far inside ``eelpipe check``'s bands
(speed 0.5 %, wave speeds 1 %, eta 0.005, zeta 0.01), which compare whole studies across
machines: a change of the model or of the steady stop that moves the baseline by 0.3 % must
fail here, while a solver change that keeps its numbers to the tolerance level passes.

Runtime: about 1 min on one core (marked slow; still run in CI).
"""

import math

import pytest

from eelpipe.calibrate import common
from eelpipe.calibrate import round1 as cal
from eelpipe.model.params import ModelParams
from eelpipe.results.casedata import build_dataset
from eelpipe.run.integrate import simulate_case

# ---- the ONE place where the CI tolerances are stated ----------------------------------------
#: study targets (B1-B5)
STUDY = {"U": 0.60, "V": 1.05, "eta": 0.786, "zeta": 0.672}
#: what the calibrated defaults achieve at the baseline (steady run; the full config's baseline
#: row under MODEL_VERSION 8, tests/golden/study_cases.csv; the same run alone: U =
#: 0.5860070, V_disp = 0.8248600, V_curv = 1.0019683, eta = 0.7924279, zeta = 0.6634785, stop at
#: 9 s after restarts at 3 and 6 s, 724 steps)
ACHIEVED = {"U": 0.5860070, "V_disp": 0.8248600, "V_curv": 1.0019683, "zeta": 0.6634785}
#: bands on the model's own values: a few times the solver's tolerance-level effect. Measured
#: (MODEL_VERSION 8, 2026-12-18, this baseline run): the same run twice, and alone against
#: inside an ensemble with two other cases, is bit for bit the same (tests/test_ensemble.py),
#: so the scale is what the tolerances leave. rtol 1e-3 -> 5e-4 (and atol_scale 1 -> 0.5): U -1.8e-4
#: (-1.95e-4) relative, V_disp -4.0e-6 (-4.8e-6), V_curv -1.1e-6 (+3.9e-6), eta -5.3e-5
#: (-5.8e-5), zeta +1.1e-5 (+3.0e-6); rtol 2e-3: U +7e-6, zeta +2.6e-5; all stop at 9 s. The
#: last cycle speed change before the stop is +1.7e-4 (so a stop one cycle later moves U by
#: about that). What must fail (measured): steady_tol 2e-3 -> 2e-2 (or 4e-3): stop at 6 s, U
#: +2.95e-3, V_disp +8.5e-5, eta +8.6e-4; C_T 1.35 -> 1.4175 (+5 %): U -1.08e-2, V_disp -3.2e-4,
#: eta -3.2e-3; C_T +1 %: U -1.8e-3. Neither moves zeta by more than 3e-6.
#: (Until 2026-12-18 these were eelpipe check's bands, 0.5 % / 1 % / 0.005 / 0.01: steady_tol x
#: 10 passed them, C_T +5 % failed only the U band, by a factor 2. Those bands compare whole
#: studies across machines and stay in check.py.)
CI_TOLERANCES = {
    "U_rel": 1.0e-3,     # 5x the tolerance effect (1.95e-4); steady_tol x 10 (+2.95e-3) fails
    "V_rel": 5.0e-5,     # 10x the tolerance effect (4.8e-6); V_disp moves 8.5e-5 at steady_tol x 10
    "eta_abs": 3.0e-4,   # 5x the tolerance effect (5.8e-5); steady_tol x 10 moves it 8.6e-4
    "zeta_abs": 1.0e-4,  # 4x the tolerance effect (2.6e-5)
}
#: the issue's aims against the study values
AIM = {"U_rel": 0.05, "V_rel": 0.05, "eta_abs": 0.01, "zeta_abs": 0.05}
#: targets the calibrated model does NOT reach (the honest part; see docs/model-choices.md)
MISSED: tuple[str, ...] = ()
#: B3: the study's |U(N=100)/U(N=40) - 1| < 0.1 %; steady runs of the defaults give
#: MODEL_VERSION 8: U40 = 0.586007, U100 = 0.586092 BL/s (+0.014 %);
#: MODEL_VERSION 11: U40 = 0.585525, U100 = 0.585800 BL/s (+0.047 %);
#: MODEL_VERSION 12: U40 = 0.586108, U100 = 0.586082 BL/s (-0.004 %)
B3_STUDY_REL = 1.0e-3


@pytest.fixture(scope="module")
def baseline():
    p = ModelParams()   # package defaults: the baseline case itself
    assert (p.E_Pa, p.D, p.freq_Hz, p.mu_b_Pa_s, p.n_links) == (1.0e5, 0.01, 1.0, 3.0e3, 40)
    res = simulate_case(p)
    ds = build_dataset(res)
    m = {k: float(ds[v].values) for k, v in (("U", "speed_BL_per_s"),
                                             ("V_disp", "wave_speed_disp_BL_per_s"),
                                             ("V_curv", "wave_speed_curv_BL_per_s"),
                                             ("eta", "efficiency"), ("zeta", "traveling_index"))}
    return res, m


def test_tolerances_match_the_calibration_module():
    """calibrate.common (reference_check.csv) uses the same tolerances as this file."""
    assert common.CI_TOLERANCES == CI_TOLERANCES


@pytest.mark.slow
def test_baseline_reaches_steady_state(baseline):
    res, m = baseline
    assert res.status == "ok", res.message
    assert all(math.isfinite(v) for v in m.values())


@pytest.mark.slow
def test_B1_speed(baseline):
    _, m = baseline
    assert m["U"] == pytest.approx(ACHIEVED["U"], rel=CI_TOLERANCES["U_rel"])
    ok = abs(m["U"] / STUDY["U"] - 1) <= AIM["U_rel"]
    assert ok == ("B1" not in MISSED)


@pytest.mark.slow
def test_B4_wave_speed_and_efficiency(baseline):
    _, m = baseline
    assert m["V_disp"] == pytest.approx(ACHIEVED["V_disp"], rel=CI_TOLERANCES["V_rel"])
    assert m["V_curv"] == pytest.approx(ACHIEVED["V_curv"], rel=CI_TOLERANCES["V_rel"])
    assert ModelParams().wave_speed_definition == "curvature"
    eta = 0.5 * (1 + ACHIEVED["U"] / ACHIEVED["V_curv"])     # the package's eta uses V_curv
    assert m["eta"] == pytest.approx(eta, abs=CI_TOLERANCES["eta_abs"])
    ok = (abs(m["eta"] - STUDY["eta"]) <= AIM["eta_abs"]
          and abs(m["V_curv"] / STUDY["V"] - 1) <= AIM["V_rel"])
    assert ok == ("B4" not in MISSED)


@pytest.mark.slow
def test_B5_travelling_index(baseline):
    _, m = baseline
    assert m["zeta"] == pytest.approx(ACHIEVED["zeta"], abs=CI_TOLERANCES["zeta_abs"])
    ok = abs(m["zeta"] - STUDY["zeta"]) <= AIM["zeta_abs"]
    assert ok == ("B5" not in MISSED)


@pytest.mark.slow
def test_the_steady_state_does_not_depend_on_the_calcium_start(baseline):
    """The default start (muscles on their periodic calcium orbit, docs/model.md §4.3) and the
    study's (Ca = CaF = 0, each muscle at rest until its first onset) end on the same periodic
    swimming: the metrics agree within what the steady stop leaves (steady_tol = 2e-3 on U;
    measured, MODEL_VERSION 12: U 0.586108 against 0.585525, +1.0e-3; V_curv -3e-6 relative;
    eta +2.9e-4; zeta +3e-6), while the rest start takes its own path there."""
    res_p, m_p = baseline
    assert res_p.params.calcium_start == "periodic"
    res_r = simulate_case(ModelParams(calcium_start="rest"))
    assert res_r.status == "ok", res_r.message
    ds = build_dataset(res_r)
    assert abs(float(ds["speed_BL_per_s"].values) / m_p["U"] - 1) < 2.0e-3
    assert abs(float(ds["wave_speed_curv_BL_per_s"].values) / m_p["V_curv"] - 1) < 1.0e-4
    assert abs(float(ds["efficiency"].values) - m_p["eta"]) < 1.0e-3
    assert abs(float(ds["traveling_index"].values) - m_p["zeta"]) < 1.0e-4
    # the two starts are different runs (not the same numbers twice)
    assert res_r.stats["n_steps"] != res_p.stats["n_steps"]


@pytest.mark.slow
def test_B3_resolution_40_vs_100_links(baseline):
    """Steady speed at N = 100 (same defaults, properties re-sampled) against the N = 40 fixture."""
    _, m40 = baseline
    res = simulate_case(ModelParams(n_links=100))
    assert res.status == "ok", res.message
    u100 = float(build_dataset(res)["speed_BL_per_s"].values)
    rel = abs(u100 / m40["U"] - 1)
    assert (rel < B3_STUDY_REL) == ("B3" not in MISSED)


def test_calibrate_quick_writes_outputs(tmp_path):
    """`eelpipe calibrate --quick`: the tiny search writes candidates.csv and chosen.yaml."""
    import csv

    import yaml

    from eelpipe.cli import main

    assert main(["calibrate", "--round", "1", "--quick", "--quiet", "--out-dir",
                 str(tmp_path)]) == 0
    with open(tmp_path / "candidates.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4                      # 2 simulations x 2 wave definitions
    assert {"U", "V_disp", "V_curv", "eta", "zeta", "loss"} <= set(rows[0])
    with open(tmp_path / "chosen.yaml") as fh:
        chosen = yaml.safe_load(fh)
    assert set(cal.CHOICE_FIELDS) <= set(chosen["chosen"])
    assert (tmp_path / "reference_check_round1.csv").exists()


def test_calibrate_round2_quick_writes_outputs(tmp_path):
    """`eelpipe calibrate --round 2 --quick`: screen, probes and confirmation run end to end,
    every probe row names its case, and a candidate with a failed probe cannot be chosen."""
    import csv

    import yaml

    from eelpipe.calibrate import round2 as r2
    from eelpipe.cli import main

    assert main(["calibrate", "--round", "2", "--quick", "--quiet", "--workers", "1",
                 "--out-dir", str(tmp_path)]) == 0
    with open(tmp_path / "chosen_round2.yaml") as fh:
        doc = yaml.safe_load(fh)
    assert doc["chosen"] is not None, "the quick search chose nothing: see candidates_round2.csv"
    with open(tmp_path / "probes_round2.csv", newline="") as fh:
        probes = list(csv.DictReader(fh))
    # 2 settings x 2 scalings of D x 2 probes, and the final candidate's 2 probes (R5)
    assert len(probes) == 2 * 2 * 2 + 2
    assert {(float(r["E_Pa"]), float(r["D"]), float(r["freq_Hz"])) for r in probes} == {
        p[:3] for p in (r2.PROBES[0], r2.PROBES[-1])}
    with open(tmp_path / "candidates_round2.csv", newline="") as fh:
        cands = list(csv.DictReader(fh))
    for c in cands:
        if c["stage"] == "R3-probes" and c["n_probe_failed"] not in ("", "0"):
            assert c["loss"] == "inf"
    assert doc["round"] == 2 and doc["quick"] is True
    assert (tmp_path / "reference_check.csv").exists()
    assert set(r2.CHOICE_FIELDS) == set(doc["chosen"])
    # a rerun computes nothing new (everything is cached in runs_round2.csv)
    n_rows = (tmp_path / "runs_round2.csv").read_text().count("\n")
    assert main(["calibrate", "--round", "2", "--quick", "--quiet", "--workers", "1",
                 "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "runs_round2.csv").read_text().count("\n") == n_rows


@pytest.mark.slow
def test_calibrate_round3_quick_scores_candidates_on_the_claims(tmp_path):
    """`eelpipe calibrate --round 3 --quick`: two candidates (the two readings of D) on the
    baseline and three 1 Hz cases, steady runs; each scored in both COD frames on the claims of
    eelpipe.results.claims, best first, and a rerun computes nothing new."""
    import csv

    import yaml

    from eelpipe.calibrate import round3 as r3
    from eelpipe.cli import main

    assert main(["calibrate", "--round", "3", "--quick", "--quiet", "--workers", "1",
                 "--out-dir", str(tmp_path)]) == 0
    with open(tmp_path / "candidates_round3.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4                          # 2 candidates x 2 COD frames
    assert {r["candidate"] for r in rows} == {"absolute", "relative"}
    assert {r["cod_frame"] for r in rows} == {"com", "body_line"}
    losses = [float(r["loss"]) for r in rows]
    assert losses == sorted(losses)
    for r in rows:
        assert r["B1"] in ("holds", "fails") and r["S3a"] == "no data"   # no 3-5 Hz cases
    # the baseline is the same case under both readings (sigma_ref = 20 E = 2 MPa there)
    base = {(r["candidate"], r["cod_frame"]): float(r["B1 U"]) for r in rows}
    assert base["absolute", "com"] == pytest.approx(base["relative", "com"], rel=1e-12)
    with open(tmp_path / "chosen_round3.yaml") as fh:
        doc = yaml.safe_load(fh)
    assert doc["round"] == 3 and doc["chosen"]["candidate"] == rows[0]["candidate"]
    assert set(doc["chosen"]["claims"]) == set(r3.SCORED_CLAIMS)
    n_rows = (tmp_path / "runs_round3.csv").read_text().count("\n")
    assert n_rows == 1 + 2 * 4
    assert main(["calibrate", "--round", "3", "--quick", "--quiet", "--workers", "1",
                 "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "runs_round3.csv").read_text().count("\n") == n_rows
