"""`sebic train` and `sebic evaluate` end to end on a tiny configuration."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from sebic.analysis.robustness import compute_robustness
from sebic.analysis.seed_survival import fallen_record, robustness_record
from sebic.cli import app
from sebic.control import resolve
from sebic.model import serialisation
from sebic.optim import load_baseline
from sebic.rl.seed_statistics import survival_rate
from tests.rl.conftest import tiny_config

runner = CliRunner()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    config = serialisation.dump(tiny_config(caps=(40, 40, 40)), root / "tiny.toml")
    result = runner.invoke(
        app,
        [
            "train",
            "--config",
            str(config),
            "--out",
            str(root / "run"),
            "--quiet",
            "--phases",
            "1,2",
            "--strides",
            "30",
            "--seed",
            "3",
        ],
    )
    return root, result


def test_train_writes_a_policy_and_reports_each_phase(trained):
    root, result = trained
    assert result.exit_code in (0, 1), result.output  # 1 = the tiny policy misses its targets (reported)
    out = result.output
    assert "phase 1: 30 strides" in out and "phase 2: 30 strides" in out and "phase 3:" not in out
    assert (root / "run" / "policy.pt").is_file()
    stored = json.loads((root / "run" / "config.json").read_text())["config"]
    assert stored["seed"] == 3 and all(p["max_strides"] == 30 for p in stored["phases"])
    assert "target: no termination over 100 strides" in out


def test_evaluate_prints_and_writes_the_comparison(trained):
    root, _ = trained
    out_json = root / "eval.json"
    result = runner.invoke(app, ["evaluate", str(root / "run" / "policy.pt"), "--strides", "5", "--out", str(out_json)])
    assert result.exit_code in (0, 1), result.output
    data = json.loads(out_json.read_text())
    assert set(data) == {"RL", "open-loop", "LQR"}
    assert data["LQR"]["strides"] == 5 and len(data["LQR"]["per_stride"]["thetas"]) == 5
    assert f"{data['LQR']['mean_velocity']:.4f}" in result.output
    assert result.exit_code == (0 if data["RL"]["strides"] == 5 and not data["RL"]["termination"] else 1)


@pytest.mark.parametrize(
    "args, message",
    [
        (["train", "--phases", "1,x"], "--phases"),
        (["train", "--phases", "2,1"], "phases must be increasing"),
        (["train", "--warm-start", "/nonexistent/gait.json"], "gait.json"),
        (["evaluate", "/nonexistent/policy.pt"], "/nonexistent/policy.pt does not exist"),
        (["evaluate", "--strides", "0"], "--strides"),
    ],
)
def test_bad_options_give_one_clear_error(args, message, tmp_path):
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "x")] if args[0] == "train" else args)
    assert result.exit_code == 2
    assert "error:" in result.output and message in result.output
    assert not (tmp_path / "x" / "policy.pt").exists()


def test_invalid_training_config_file_names_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 0\nbatch_size = -4\n")
    result = runner.invoke(app, ["train", "--config", str(bad), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2 and "batch_size" in result.output
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("sede = 0\n")
    result = runner.invoke(app, ["train", "--config", str(unknown), "--out", str(tmp_path / "run")])
    assert result.exit_code == 2 and "sede" in result.output
    assert not (tmp_path / "run").exists()


def test_train_seeds_trains_each_seed_and_gathers_them(tmp_path):
    config = serialisation.dump(tiny_config(caps=(20, 20, 20)), tmp_path / "tiny.toml")
    out = tmp_path / "seeds"
    args = ["train", "--config", str(config), "--out", str(out), "--quiet", "--phases", "1"]
    args += ["--seeds", "2,0", "--jobs", "1"]
    result = runner.invoke(app, args)
    data = json.loads((out / "seeds.json").read_text())
    ok = all(all(s["final"]["targets"].values()) for s in data["summaries"])
    assert result.exit_code == (0 if ok else 1), result.output
    assert data["seeds"] == [0, 2] and data["phases"] == [1] and data["profile"] == "paper"
    for seed in (0, 2):
        assert (out / f"seed-{seed}" / "policy.pt").is_file() and (out / f"seed-{seed}" / "seed_summary.json").is_file()
        final = data["summaries"][[0, 2].index(seed)]["final"]
        assert f"seed {seed}: {final['strides']}/{final['requested']} strides" in result.output
    iqm = data["statistics"]["mean_return"]["iqm"]
    assert f"IQM mean_return over 2 seeds: {iqm:.4g}" in result.output
    assert not (out / "seed-1").exists() and not (out / "policy.pt").exists()
    # each seed's robustness survival rate (quick protocol by default) and its IQM over the seeds
    assert data["survival_protocol"] == "quick" and set(data["survival"]) == {"0", "2"}
    policy = resolve(out / "seed-0" / "policy.pt", gait=load_baseline())
    try:
        results = compute_robustness([policy], True, gait=load_baseline())
        direct, record = survival_rate(results.to_dict(), policy.name), robustness_record(results, policy.name)
    except ValueError:  # the tiny policy does not walk: it survives nothing
        direct, record = 0.0, fallen_record()
    assert data["survival"]["0"] == direct
    assert data["robustness"]["0"] == json.loads(json.dumps(record))  # the seed's whole record, as JSON
    assert data["statistics"]["survival"]["iqm"] == pytest.approx(np.mean(list(data["survival"].values())))


def test_train_push_adds_phase_4_and_records_it(tmp_path):
    config = serialisation.dump(tiny_config(), tmp_path / "tiny.toml")
    base = ["train", "--config", str(config), "--quiet", "--strides", "20", "--phases", "4"]
    refused = runner.invoke(app, [*base, "--out", str(tmp_path / "refused")])
    assert refused.exit_code == 2 and "TrainingConfig.push" in refused.output
    assert not (tmp_path / "refused" / "config.json").exists()
    result = runner.invoke(app, [*base, "--push", "--out", str(tmp_path / "run")])
    assert result.exit_code in (0, 1), result.output
    assert "phase 4: 20 strides" in result.output
    stored = json.loads((tmp_path / "run" / "training.json").read_text())["config"]["push"]
    assert stored["stopping"]["max_strides"] == 20 and stored["weights"]["w_r"] == 2.0


def test_train_encoder_feeds_the_networks_the_code_and_refuses_a_file_that_is_not_one(tmp_path):
    from sebic.rl.encoder import StateEncoder, train_encoder
    from sebic.rl.policy import EncodedImpactState, PolicyController

    config = serialisation.dump(tiny_config(caps=(20, 20, 20)), tmp_path / "tiny.toml")
    base = ["train", "--config", str(config), "--quiet", "--phases", "1"]
    (tmp_path / "junk.pt").write_bytes(b"not an encoder")
    refused = runner.invoke(app, [*base, "--encoder", str(tmp_path / "junk.pt"), "--out", str(tmp_path / "refused")])
    assert refused.exit_code == 2 and "not a state encoder file" in refused.output
    assert not (tmp_path / "refused").exists()
    states = load_baseline().impact_state + np.random.default_rng(0).normal(size=(200, 6)) * 0.05
    encoder, _ = train_encoder(states, epochs=5)
    encoder.save(tmp_path / "encoder.pt")
    result = runner.invoke(app, [*base, "--encoder", str(tmp_path / "encoder.pt"), "--out", str(tmp_path / "run")])
    assert result.exit_code in (0, 1), result.output
    policy = PolicyController.load(tmp_path / "run" / "policy.pt")
    features = policy.policy.actor.features_extractor
    assert isinstance(features, EncodedImpactState) and features.features_dim == 3
    assert policy.meta["training"]["config"]["encoder"] == str(tmp_path / "encoder.pt")
    assert isinstance(StateEncoder.load(tmp_path / "encoder.pt"), StateEncoder)


def test_encoder_command_writes_a_profile_tagged_encoder_that_train_accepts_only_for_its_profile(tmp_path):
    """sebic encoder: the file records its profile and the held-out report; train refuses it on another profile."""
    from sebic.rl.encoder import StateEncoder

    out = tmp_path / "enc.pt"
    made = runner.invoke(app, ["encoder", "--states", "60", "--epochs", "3", "--seed", "1", "--out", str(out)])
    assert made.exit_code == 0, made.output
    encoder = StateEncoder.load(out)
    assert encoder.profile == "paper" and encoder.report is not None
    assert encoder.report.n_train == 42 and encoder.report.n_eval == 18 and encoder.report.seed == 1
    assert f"wrote {out}" in made.output
    config = serialisation.dump(tiny_config(caps=(20, 20, 20)), tmp_path / "tiny.toml")
    refused = runner.invoke(
        app,
        ["train", "--config", str(config), "--quiet", "--phases", "1", "--profile", "realisable"]
        + ["--encoder", str(out), "--out", str(tmp_path / "refused")],
    )
    assert refused.exit_code == 2
    assert "trained on profile 'paper' states, not on the gait's 'realisable'" in refused.output
    assert not (tmp_path / "refused").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "enc.json"], "--out must be a .pt file"),
        (["--states", "5"], "--states must be an integer >= 10"),
        (["--epochs", "0"], "--epochs must be an integer >= 1"),
        (["--profile", "realisable", "--gait", "sebic/data/baseline.json"], "belongs to profile 'paper'"),
    ],
)
def test_encoder_command_refuses_bad_options_and_writes_nothing(tmp_path, monkeypatch, args, message):
    from importlib import resources

    data = resources.files("sebic").joinpath("data")
    args = [a.replace("sebic/data/", f"{data}/") for a in args]
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["encoder", "--out", "enc.pt", *args])
    assert result.exit_code == 2 and message in result.output, result.output
    assert list(tmp_path.iterdir()) == []


def test_a_terminated_multi_seed_run_takes_its_workers_down_with_it(tmp_path):
    """`kill` (SIGTERM) on `sebic train --seeds` exits 130 like Ctrl-C and its joblib workers end too:
    none runs on, orphaned, into the run directories."""
    import subprocess
    import sys
    import time

    import psutil

    config = serialisation.dump(tiny_config(caps=(50_000, 50_000, 50_000)), tmp_path / "long.toml")
    cmd = [sys.executable, "-m", "sebic.cli", "train", "--config", str(config), "--quiet"]
    cmd += ["--seeds", "0-1", "--jobs", "2", "--survival", "none", "--out", str(tmp_path / "run")]
    parent = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while True:  # both seeds have started training in their workers
            started = [p for p in (tmp_path / "run").glob("seed-*/config.json")]
            if len(started) == 2 or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert len(started) == 2, "the workers never started"
        workers = psutil.Process(parent.pid).children(recursive=True)
        assert len(workers) >= 2
        parent.terminate()
        _, err = parent.communicate(timeout=60)
    finally:
        parent.kill() if parent.poll() is None else None
    assert parent.returncode == 130 and "interrupted" in err
    _, alive = psutil.wait_procs(workers, timeout=30)
    assert alive == [], f"workers still running: {[p.pid for p in alive]}"


@pytest.fixture(scope="module")
def speed_trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("speed")
    config = serialisation.dump(tiny_config(caps=(20, 20, 20)), root / "tiny.toml")
    args = ["train", "--profile", "realisable", "--config", str(config), "--vref-range", "1.0,1.6"]
    result = runner.invoke(app, [*args, "--out", str(root / "run"), "--quiet", "--strides", "20"])
    return root, result


def test_train_vref_range_trains_a_policy_that_observes_the_speed(speed_trained):
    root, result = speed_trained
    assert result.exit_code in (0, 1), result.output
    policy = resolve(root / "run" / "policy.pt")
    assert policy.speed_conditioned and policy.meta["v_ref_range"] == [1.0, 1.6]
    assert "speed schedule 1 -> 1.6 -> 1.3 m/s" in result.output and "gain schedule" in result.output
    stored = json.loads((root / "run" / "config.json").read_text())["config"]
    assert stored["env"]["v_ref_range"] == [1.0, 1.6] and stored["env"]["observation"] == "impact_speed"


def test_train_residual_ships_a_policy_that_carries_its_base(tmp_path):
    config = serialisation.dump(tiny_config(caps=(20, 20, 20)), tmp_path / "tiny.toml")
    args = ["train", "--profile", "realisable", "--config", str(config), "--vref-range", "1.0,1.6", "--residual", "0.3"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "run"), "--quiet", "--strides", "20"])
    assert result.exit_code in (0, 1), result.output
    policy = resolve(tmp_path / "run" / "policy.pt")
    assert policy.residual is not None and policy.residual.scale == 0.3
    assert policy.residual.schedule.range == (1.0, 1.6)
    stored = json.loads((tmp_path / "run" / "config.json").read_text())["config"]
    assert stored["env"]["residual"] == 0.3


def test_evaluate_vref_schedule_tracks_beside_the_gain_schedule(speed_trained):
    root, _ = speed_trained
    out_json = root / "track.json"
    args = ["evaluate", str(root / "run" / "policy.pt"), "--profile", "realisable", "--vref-schedule", "1.0,1.6,1.2"]
    result = runner.invoke(app, [*args, "--segment-strides", "6", "--out", str(out_json)])
    assert result.exit_code in (0, 1), result.output
    data = json.loads(out_json.read_text())
    policy, schedule = data["runs"]
    assert schedule["controller"] == "gain schedule" and schedule["speeds"] == [1.0, 1.6, 1.2]
    assert schedule["v_ref"] == [1.0] * 6 + [1.6] * 6 + [1.2] * 6
    assert schedule["segments"][0]["settle"] == 0  # it starts on the family's 1.0 m/s gait
    assert result.exit_code == (0 if not policy["termination"] else 1)
    assert "gain schedule" in result.output and "strides to settle" not in result.output


@pytest.mark.parametrize(
    "args, message",
    [
        (["train", "--vref-range", "1.0"], "--vref-range must be 2 speeds"),
        (["train", "--vref-range", "1.0,x"], "--vref-range must be comma-separated speeds"),
        (["train", "--profile", "realisable", "--vref-range", "0.8,2.6", "--strides", "5"], "outside what the speed"),
        (["train", "--vref-range", "1.0,-1"], "positive"),
        (["train", "--residual", "2.5"], "EnvConfig.residual"),
        (["train", "--residual", "-0.1"], "EnvConfig.residual"),
        (["evaluate", "--vref-schedule", "1.0,1.8"], "'paper' ships no rl-speed policy"),
        (["evaluate", "--vref-schedule", "1.0,inf"], "positive and finite"),
    ],
)
def test_bad_speed_options_give_one_clear_error(args, message, tmp_path):
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "x")] if args[0] == "train" else args)
    assert result.exit_code == 2, result.output
    assert "error:" in result.output and message in result.output
    assert not (tmp_path / "x").exists()


def test_evaluate_vref_schedule_refuses_a_policy_that_does_not_observe_the_speed(speed_trained):
    root, _ = speed_trained
    args = ["evaluate", "sebic/data/policy_realisable.pt", "--profile", "realisable", "--vref-schedule", "1.0,1.2"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "does not observe v_ref" in result.output
    args = ["evaluate", str(root / "run" / "policy.pt"), "--profile", "realisable", "--vref-schedule", "1.0,1.8"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "outside the policy's training range [1.0, 1.6]" in result.output


def test_train_without_config_trains_the_profiles_default_and_with_one_that_file(tmp_path, monkeypatch):
    """``sebic train --profile realisable`` hands the trainer the profile's default training
    (``sebic/data/train_realisable.toml``); given ``--config``, that file over the library's defaults."""
    from sebic import profiles
    from sebic.rl import training
    from sebic.rl.config import TrainingConfig

    handed = []

    def capture(cfg, **_):
        handed.append(cfg)
        raise ValueError("captured, not trained")

    monkeypatch.setattr(training, "train_phases", capture)
    real = profiles.load("realisable")
    tiny = serialisation.dump(tiny_config(caps=(20, 20, 20)), tmp_path / "tiny.toml")
    for extra in ([], ["--config", str(tiny)]):
        result = runner.invoke(app, ["train", "--profile", "realisable", *extra, "--out", str(tmp_path / "run")])
        assert result.exit_code == 2 and "captured, not trained" in result.output
    assert handed[0] == TrainingConfig.default_for(real) and handed[0].env.residual == 0.25
    assert handed[1] == tiny_config(caps=(20, 20, 20)).for_profile(real) and handed[1].env.residual == 0.0
    assert not (tmp_path / "run" / "policy.pt").exists()
