"""The README's headline numbers are the committed figures' (docs/figures, written by `make figures`): when a
figure is regenerated, this test makes the README follow. Also: every doc is reachable from the README's
map, every link resolves, and the README and the docs it owns carry no change-log sentences."""

import json
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
README = (ROOT / "README.md").read_text()
TEXT = " ".join(README.split())  # one line: sentences wrap anywhere
# Docs that other branches add (the lead merges them): linked from the map before they exist here.
PENDING = {"docs/EVENTS.md", "docs/STRIDE_CONTROL.md"}
# Docs moved out of the README, whose wording this test holds to the no-change-log rule.
MOVED = ("CLI.md", "CONTROL.md", "LAYOUT.md", "PERFORMANCE.md", "PYTHON.md", "RELIABILITY.md", "RESULTS.md",
         "SCALING.md", "TERRAIN.md", "TRAINING.md", "PITCHING.md")


def _json(name):
    return json.loads((FIG / name).read_text())


def _find(pattern):
    m = re.search(pattern, TEXT)
    assert m, f"README: no match for {pattern!r}"
    return m.groups()


def _numbers(text):
    return re.findall(r"[-+]?\d+(?:\.\d+)?%?", text)


def test_claims_summary_is_the_claims_figure():
    summary = _json("claims.json")["summary"]
    got = _find(r"\*\*(\d+) of the paper's (\d+) checkable claims are reproduced\*\*, (\d+) partly and (\d+) not")
    assert tuple(map(int, got)) == (summary["reproduced"], sum(summary.values()), summary["partly"], summary["not"])


def test_claims_table_rows_are_the_claims_figure():
    claims = {c["id"]: c for c in _json("claims.json")["claims"]}
    rows = re.findall(r"^\| (.+?) \| `(\w+)` \| (.+?) \| (.+?) \|$", README, flags=re.M)
    assert [r[1] for r in rows] == list(claims), "one row per claim, in the figure's order"
    for _, cid, model, status in rows:
        assert status.strip("*") == claims[cid]["status"], cid
        shown, source = _numbers(model), set(_numbers(claims[cid]["model"]))
        assert set(shown) <= source, f"{cid}: {shown} not all in {claims[cid]['model']!r}"


def test_speed_line_is_the_bench_figure():
    bench = _json("bench.json")
    one = bench["throughput"]["batch_t1_n1024"]
    us, rate, threads, scipy = _find(r"a jogging stride in (\d+) us on one core \(([\d ]+) strides/s for a batch of "
                                     r"1024\), ([\d.]+)x that on two threads, (\d+)x SciPy")
    assert int(us) == round(one["us_per_stride"])
    assert int(rate.replace(" ", "")) == round(one["strides_per_second"])
    assert threads == f"{bench['ratios']['threads_2_over_1_n1024']:.2f}"
    assert int(scipy) == round(bench["ratios"]["batch_vs_scipy_per_core"])


def test_rl_line_is_the_evaluation_figure():
    ev = _json("rl/evaluate.json")
    s = ev["summary"]
    seeds, nominal, gait, dr, dr_gait, falls, gait_falls = _find(
        r"PPO, (\d+) seeds of 10\^6 strides, tracks the commanded speed to ([\d.]+) m/s against the best open-loop "
        r"gait's ([\d.]+) m/s; under the paper's kicks and domain randomisation to ([\d.]+) m/s \(gait: ([\d.]+)\) "
        r"and falls in ([\d.]+)% of the episodes \(gait: ([\d.]+)%\)")
    assert int(seeds) == len(ev["models"]) and all(m["num_timesteps"] >= 10**6 for m in ev["models"])
    assert nominal == f"{s['nominal']['policy']['speed_error'][0]:.4f}"
    assert gait == f"{s['nominal']['best_gait']['speed_error'][0]:.4f}"
    assert dr == f"{s['perturbed_dr']['policy']['speed_error'][0]:.4f}"
    assert dr_gait == f"{s['perturbed_dr']['best_gait']['speed_error'][0]:.4f}"
    assert falls == f"{100 * s['perturbed_dr']['policy']['fall_rate'][0]:.1f}"
    assert gait_falls == f"{100 * s['perturbed_dr']['best_gait']['fall_rate'][0]:.1f}"


# The baselines of the one-controller comparison (docs/RL.md): the open-loop gait, the two stride-map
# controllers and the residual trained on randomisation; the candidate is the mixture-trained residual.
BASELINES = ("best_gait", "control:lqr", "control:library", "ppo_residual_lqr")
CANDIDATE = "ppo_residual_mixture"


def test_one_controller_line_is_the_comparison_figure():
    ev = _json("rl_compare/evaluate.json")
    s = ev["summary"]

    def gap(cond, metric):
        groups = s[cond]["groups"]
        best = min(groups[b]["metrics"][metric]["iqm"] for b in BASELINES)
        return groups[CANDIDATE]["metrics"][metric]["iqm"] - best

    seeds, speed, kick_lo, kick_hi, strong, rough = _find(
        r"`configs/ppo_residual_mixture.yaml`, (\d+) seeds\) loses to the best baseline by ([\d.]+) m/s of nominal "
        r"speed error and ([\d.]+)-([\d.]+) m/s under kicks, by ([\d.]+) points of falls under doubled kicks and "
        r"by ([\d.]+) points on rough ground")
    runs = [m for m in ev["models"] if m.get("config_name") == CANDIDATE]
    assert int(seeds) == len(runs) and all(m["num_timesteps"] >= 10**6 for m in runs)
    assert speed == f"{gap('nominal', 'speed_error'):.4f}"
    kicks = [gap(c, "speed_error") for c in ("perturbed", "perturbed_dr", "strong")]
    assert all(k > 0 for k in kicks) and (kick_lo, kick_hi) == (f"{min(kicks):.4f}", f"{max(kicks):.4f}")
    assert strong == f"{100 * gap('strong', 'fall_rate'):.1f}"
    assert rough == f"{100 * gap('rough', 'fall_rate'):.1f}"


def test_snippet_eigenvalues_are_the_analyze_figure():
    jogging = next(g for g in _json("analyze.json") if g["gait"] == "jogging")
    (shown,) = _find(r'analyze\("jogging"\)\["eigenvalues_abs"\]\) # \[([\d., ]+)\]')
    assert shown == ", ".join(f"{v:.4f}" for v in jogging["eigenvalues_abs"])


def test_chaotic_gait_exponent_is_the_attractor_figure():
    line = next(ln for ln in (FIG / "attractor.txt").read_text().splitlines()
                if ln.startswith("nonperiodic_leg_force with LO rule leg_force"))
    exponent = float(re.search(r"Lyapunov exponent ([\d.]+)", line).group(1))
    assert "chaotic after 6000 strides" in line
    (shown,) = _find(r"runs 6000 strides with a largest Lyapunov exponent of ([\d.]+) per stride")
    assert shown == f"{exponent:.4f}"


def test_gifs_are_small_and_real_time():
    from PIL import Image

    for name in ("jogging.gif", "jogging_step.gif"):
        assert f"docs/figures/{name}" in README
        path = FIG / name
        assert path.stat().st_size < 1.5e6, name
        with Image.open(path) as im:
            frames, delay = im.n_frames, im.info["duration"]
        # the render command's own account of it (docs/figures/*.txt, from `make figures`)
        log = (FIG / name.replace(".gif", ".txt")).read_text()
        fps, video, simulated = re.search(r"(\d+) frames at (\d+) fps = ([\d.]+) s of video for ([\d.]+) s simulated",
                                          log).groups()[1:]
        assert delay == 1000 // int(fps) and frames == round(float(video) * int(fps)) + 1
        assert abs(float(video) - float(simulated)) <= 1 / int(fps), log


def test_every_doc_is_on_the_map_and_every_link_resolves():
    links = set(re.findall(r"\]\(((?:docs/)?[^)#\s]+)(?:#[^)]*)?\)", README))
    docs = {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")}
    assert docs <= links, f"docs not on the README's map: {sorted(docs - links)}"
    missing = {link for link in links if not (ROOT / link).exists()} - PENDING
    assert not missing, missing
    for name in MOVED:
        text = (ROOT / "docs" / name).read_text()
        for link in re.findall(r"\]\(([^)#\s:]+)(?:#[^)]*)?\)", text):
            assert (ROOT / "docs" / link).exists() or f"docs/{link}" in PENDING, f"docs/{name}: {link}"


@pytest.mark.parametrize("name", ["README.md", *(f"docs/{n}" for n in MOVED)])
def test_no_change_log_sentences(name):
    text = (ROOT / name).read_text()
    bad = re.findall(r"[^.\n]*\b(?:used to be|used to|no longer|earlier default|previous default|now)\b[^.\n]*",
                     text, flags=re.I)
    assert not bad, bad


def test_readme_is_a_front_door():
    assert len(README.splitlines()) <= 200
    first_screen = "\n".join(README.splitlines()[:20])
    assert "jogging.gif" in first_screen and "make demo" in first_screen


def test_pitching_line_is_the_pitching_claims_figure():
    doc = _json("claims_pitching.json")
    run = doc["findings"]["running"]
    point, pitching, robot, eig, kept, partly, missed = _find(
        r"running's periodic gait goes from ([\d.]+) to ([\d.]+) m/s \(robot: ([\d.]+)\) and is unstable \(max "
        r"\|eigenvalue\|\s+([\d.]+)\), jogging has no period-1 gait, and (\d+) of the 12 claims stay reproduced "
        r"\((\d+) partly, (\d+) not\)")
    speeds = (f"{run['point_speed']:.3f}", f"{run['pitching_speed']:.3f}", f"{run['robot_speed']}")
    assert (point, pitching, robot) == speeds
    assert eig == f"{run['pitching_max_abs']:.3f}" and not run["pitching_stable"]
    jogging = next(g for g in doc["gaits"] if g["gait"] == "jogging")
    assert not jogging["pitching"]["periodic"]
    s = doc["summary"]["pitching"]
    assert (int(kept), int(partly), int(missed)) == (s["reproduced"], s["partly"], s["not"])
    assert sum(s.values()) == 12
