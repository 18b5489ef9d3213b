"""Every command honours its config: an option left unset never overrides a config value (the attractor's
``--lo-rule`` included, whose default without a config is Fig. 12's leg_force)."""

import json

import pytest

from rhex_gym import analysis
from rhex_gym.cli import main

CONFIG = """
[plant]
lo_rule = "rest_length"

[gait]
preset = "running"
"""


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "running_rest_length.toml"
    p.write_text(CONFIG)
    return str(p)


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_gaits_honours_the_config(capsys, config):
    rows = run_json(capsys, "gaits", "--config", config, "--json", "--strides", "20")
    assert rows and {r["lo_rule"] for r in rows} == {"rest_length"}


def test_analyze_honours_the_config(capsys, config):
    r = run_json(capsys, "analyze", "--config", config, "--json")
    assert (r["gait"], r["lo_rule"]) == ("running", "rest_length")


def test_attractor_honours_the_config(capsys, config):
    r = run_json(capsys, "attractor", "--config", config, "--json", "--strides", "60")
    assert r["lo_rule"] == "rest_length"
    honoured = analysis.attractor("running", "rest_length", 60)
    overridden = analysis.attractor("running", "leg_force", 60)
    assert (r["strides"], r["end"], r["mean_speed"]) == (honoured["strides"], honoured["end"], honoured["mean_speed"])
    assert (r["strides"], r["mean_speed"]) != (overridden["strides"], overridden["mean_speed"])
    assert r["mean_speed_strides"] == min(analysis.ATTRACTOR_TAIL, r["strides"])
    # Without a config, Fig. 12's defaults: jogging under leg_force.
    d = run_json(capsys, "attractor", "--json", "--strides", "20")
    assert (d["gait"], d["lo_rule"]) == ("jogging", "leg_force")


def test_attractor_says_over_what_its_mean_speed_is_taken(capsys):
    assert main(["attractor", "--strides", "50"]) == 0
    out = capsys.readouterr().out
    assert "over the last 50 strides" in out and "transient" in out


def test_atlas_honours_the_config(capsys, config, tmp_path):
    axes = ["--x", "t_c:0.40:0.46:2", "--y", "phi_s:0.8:0.9:1"]
    assert main(["atlas", "--config", config, *axes, "--out", str(tmp_path / "a.json")]) == 0
    given = ["--gait", "running", "--lo-rule", "rest_length"]
    assert main(["atlas", *given, *axes, "--out", str(tmp_path / "b.json")]) == 0
    assert main(["atlas", *axes, "--out", str(tmp_path / "c.json")]) == 0
    capsys.readouterr()
    a, b, c = (json.loads((tmp_path / f"{k}.json").read_text())["cells"] for k in "abc")
    assert a == b, "the config's gait and rule are the ones used"
    assert a != c, "and they make a difference here"


def test_baselines_honour_the_domain_file(capsys, tmp_path):
    domain = tmp_path / "domain.yaml"
    domain.write_text(
        "perturbations: {perturbation_probability: 0.5, perturbation_speed: 0.1, perturbation_heading: 0.1,"
        " perturbation_phase: 0.01}\n"
        "strong_perturbations: {perturbation_probability: 0.1, perturbation_speed: 0.8,"
        " perturbation_heading: 0.8, perturbation_phase: 0.08}\n"
        "randomisation: {mass: [8.0, 8.5]}\n"
    )
    out = tmp_path / "out"
    argv = ["baselines", "--domain", str(domain), "--conditions", "perturbed_dr", "--episodes", "1", "--strides", "5",
            "--no-plot", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    r = json.loads((out / "benchmark.json").read_text())
    assert r["domain"] == str(domain)
    assert r["domain_spec"]["randomisation"] == {"mass": [8.0, 8.5]}
    assert r["domain_spec"]["perturbations"]["perturbation_probability"] == 0.5


def test_render_honours_the_config(capsys, config, tmp_path):
    def gif(*argv):
        out = tmp_path / f"{len(list(tmp_path.glob('*.gif')))}.gif"
        assert main(["render", "--strides", "2", "--settle", "1", "--width", "64", "--height", "48", "--no-mp4",
                     "--out", str(out), *argv]) == 0
        return capsys.readouterr().out, out.read_bytes()

    text, honoured = gif("--config", config)
    assert text.startswith("running:"), text  # the config's [gait] preset
    assert gif("--config", config, "--gait", "running")[1] == honoured
    plain = tmp_path / "running.toml"
    plain.write_text('[gait]\npreset = "running"\n')
    assert gif("--config", str(plain))[1] != honoured  # the config's liftoff rule (rest_length) is in force
