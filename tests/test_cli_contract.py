"""The CLI's exit-code and output contract (docs/cli.md), table-driven over every command.

Every case gives bad input (a missing, directory, empty, truncated, binary or wrong-kind file, a bad
option value, an unusable or occupied ``--out``) and must exit 2 with exactly one ``error:`` line on
stderr naming the file or option, no traceback, and nothing in the workspace written or changed.
The checks come before any expensive work, so each case takes well under a second (the first
policy case imports torch). Then: an interrupted or failing write leaves the previous output as it
was, and a rerun removes the stale files of the previous run of the same command.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from importlib.resources import files
from pathlib import Path

import pytest
from typer.testing import CliRunner

import sebic.report.leg_figures as leg_figures
from sebic.cli import app
from sebic.outputs import MANIFEST, STAGING, OutputError, OutputFolder

DROP = "[drop]\nheight = 0.02\nduration = 0.05\n"
GRID = "[axes]\nk_hip = [100.0]\n"
SHIPPED_POLICY = Path(__file__).resolve().parents[1] / "sebic" / "data" / "policy.pt"
POLICIES = ("empty", "text", "dictjson", "sb3", "trunc")  # .pt files, each with a valid .json beside it


def _workspace(ws: Path) -> None:
    """Bad and good input files, and output locations in each state, under ``ws``."""
    (ws / "drop.toml").write_text('kind = "drop"\n' + DROP)
    (ws / "grid.toml").write_text(GRID)
    (ws / "empty.json").write_text("")
    (ws / "binary.json").write_bytes(b"\xff\xfe\x00\x81\x93binary")
    (ws / "truncated.json").write_text('{"leg": {"leg": ')
    (ws / "list.json").write_text("[1, 2, 3]\n")
    (ws / "dict.json").write_text('{"a": 1}\n')
    (ws / "scenario.yaml").write_text("kind: drop\n")
    (ws / "dir.toml").mkdir()
    (ws / "paper_gait.json").write_bytes(files("sebic.data").joinpath("baseline.json").read_bytes())
    (ws / "dir.pt").mkdir()
    (ws / "adir").mkdir()
    (ws / "file").write_text("a regular file in the way\n")
    (ws / "foreign").mkdir()
    (ws / "foreign" / "notes.txt").write_text("not sebic's\n")
    for other in (ws / "other", ws / "g_figures"):  # outputs of a command none of the cases runs there
        other.mkdir()
        (other / "designs.csv").write_text("x\n")
        (other / MANIFEST).write_text(json.dumps({"command": "elsewhere", "files": ["designs.csv"]}))
    (ws / "f_figures").mkdir()
    (ws / "f_figures" / "mine.png").write_bytes(b"png")
    # policies: a .pt that is no policy, each with a valid metadata file
    meta = json.dumps({"bounds": {"low": [0.0] * 6, "high": [1.0] * 6}})
    (ws / "empty.pt").write_bytes(b"")
    (ws / "text.pt").write_text("a policy? no\n")
    (ws / "dictjson.pt").write_text('{"policy": 1}\n')
    with zipfile.ZipFile(ws / "sb3.pt", "w") as zf:  # an SB3-style zip without the policy
        zf.writestr("data", '{"policy_class": "MlpPolicy"}')
        zf.writestr("_stable_baselines3_version", "2.0")
    (ws / "trunc.pt").write_bytes(SHIPPED_POLICY.read_bytes()[: SHIPPED_POLICY.stat().st_size // 2])
    for name in POLICIES:
        (ws / f"{name}.json").write_text(meta)
    (ws / "lone.pt").write_bytes(SHIPPED_POLICY.read_bytes())
    (ws / "badmeta.pt").write_bytes(SHIPPED_POLICY.read_bytes())
    (ws / "badmeta.json").write_text("[1]\n")
    (ws / "policy.txt").write_text("x\n")
    # a gait without its fixed point
    gait = json.loads((SHIPPED_POLICY.parent / "baseline.json").read_text())
    del gait["impact_state"]
    (ws / "noimpact.json").write_text(json.dumps(gait))


def _outs(cmd: list[str], *, folder: bool = True) -> list[tuple[str, list[str], str]]:
    """The --out cases of a command: an existing file, a path under a file and, for output folders,
    one holding another command's outputs and one holding foreign files."""
    cases = [
        (f"{cmd[0]}-out-file", [*cmd, "--out", "{ws}/file"], "file"),
        (f"{cmd[0]}-out-under-file", [*cmd, "--out", "{ws}/file/sub"], "file/sub"),
    ]
    if folder:
        cases += [
            (f"{cmd[0]}-out-other-command", [*cmd, "--out", "{ws}/other"], "sebic elsewhere"),
            (f"{cmd[0]}-out-foreign-files", [*cmd, "--out", "{ws}/foreign"], "notes.txt"),
        ]
    return cases


def _files(opt_cmd: list[str], option: str, *, names: tuple[str, ...]) -> list[tuple[str, list[str], str]]:
    """One case per bad input file ``name`` given to ``option``."""
    out = []
    for name in names:
        args = [*opt_cmd, "{ws}/" + name] if option == "" else [*opt_cmd, option, "{ws}/" + name]
        out.append((f"{opt_cmd[0]}{option}-{name}", args, name))
    return out


BAD_FILES = ("nope.json", "dir.toml", "empty.json", "binary.json", "truncated.json", "list.json", "dict.json")
BAD_POLICIES = ("missing.pt", "dir.pt", *(f"{p}.pt" for p in POLICIES), "lone.pt", "badmeta.pt", "policy.txt")
SIM = ["simulate", "{ws}/drop.toml"]
PAS = ["passive", "--grid", "{ws}/grid.toml", "--jobs", "1"]
ROB = ["robustness", "--quick", "--jobs", "1"]
BAS = ["basins", "--jobs", "1"]

CASES: list[tuple[str, list[str], str]] = [
    # simulate: CONFIG, options, --out
    *_files(["simulate", "--out", "{ws}/o"], "", names=(*BAD_FILES, "scenario.yaml")),
    ("simulate-no-config", ["simulate"], "config"),
    ("simulate-profile", [*SIM, "--profile", "fastest"], "--profile"),
    ("simulate-format", [*SIM, "--format", "xlsx"], "--format"),
    ("simulate-unknown-option", [*SIM, "--frobnicate"], "--frobnicate"),
    *_outs(SIM),
    # optimise: options, --out (a file) and its figures folder
    ("optimise-vref-negative", ["optimise", "--vref", "-1"], "--vref"),
    ("optimise-vref-nan", ["optimise", "--vref", "nan"], "--vref"),
    ("optimise-vref-text", ["optimise", "--vref", "fast"], "--vref"),
    ("optimise-max-iter", ["optimise", "--max-iter", "0"], "--max-iter"),
    ("optimise-method", ["optimise", "--method", "magic"], "--method"),
    ("optimise-bounds", ["optimise", "--bounds", "tight"], "--bounds"),
    ("optimise-codesign", ["optimise", "--codesign", "k_foo", "--out", "{ws}/g.json"], "k_foo"),
    ("optimise-min-damping", ["optimise", "--min-damping", "-1", "--codesign", "b_knee"], "--min-damping"),
    ("optimise-min-damping-no-damper", ["optimise", "--min-damping", "0.5", "--codesign", "k_hip"], "min_damping"),
    ("optimise-recovery", ["optimise", "--recovery", "0"], "--recovery"),
    ("optimise-max-peak-bw", ["optimise", "--max-peak-bw", "0"], "--max-peak-bw"),
    ("optimise-max-peak-bw-nan", ["optimise", "--max-peak-bw", "nan"], "--max-peak-bw"),
    ("optimise-out-dir", ["optimise", "--out", "{ws}/adir"], "adir"),
    ("optimise-out-under-file", ["optimise", "--out", "{ws}/file/g.json"], "file/g.json"),
    ("optimise-figures-other", ["optimise", "--out", "{ws}/g.json"], "g_figures"),
    ("optimise-figures-foreign", ["optimise", "--out", "{ws}/f.json"], "f_figures"),
    ("optimise-profile-unknown", ["optimise", "--profile", "fastest", "--out", "{ws}/g.json"], "--profile"),
    ("optimise-profile-file-missing", ["optimise", "--profile", "{ws}/nope.toml"], "nope.toml"),
    ("optimise-profile-file-bad", ["optimise", "--profile", "{ws}/list.json"], "list.json"),
    ("optimise-profile-collocation", ["optimise", "--profile", "realisable", "--method", "collocation"], "method"),
    ("optimise-contact-simulator", ["optimise", "--contact", "scheduled"], "--contact"),
    ("optimise-contact-unknown", ["optimise", "--method", "collocation", "--contact", "rigid"], "--contact"),
    (
        "optimise-contact-recovery",
        ["optimise", "--method", "collocation", "--contact", "scheduled", "--recovery", "2"],
        "--recovery",
    ),
    ("family-speeds-reversed", ["family", "--speeds", "2:1:0.1"], "--speeds"),
    ("family-speeds-text", ["family", "--speeds", "fast"], "--speeds"),
    ("family-speeds-negative", ["family", "--speeds", "1.0,-1"], "--speeds"),
    ("family-max-iter", ["family", "--max-iter", "0"], "--max-iter"),
    ("family-jobs", ["family", "--speeds", "1.5", "--jobs", "0"], "--jobs"),
    ("family-profile", ["family", "--profile", "fastest"], "--profile"),
    ("family-out-dir", ["family", "--speeds", "1.5", "--out", "{ws}/adir"], "adir"),
    ("frontier-caps-text", ["frontier", "--caps", "soft"], "--caps"),
    ("frontier-caps-negative", ["frontier", "--caps", "10,-1"], "--caps"),
    ("frontier-caps-reversed", ["frontier", "--caps", "20:10:1"], "--caps"),
    ("frontier-max-iter", ["frontier", "--max-iter", "0"], "--max-iter"),
    ("frontier-codesign", ["frontier", "--codesign", "k_hip,spring", "--no-survey"], "--codesign"),
    ("frontier-codesign-repeated", ["frontier", "--codesign", "k_hip,k_hip", "--no-survey"], "repeats"),
    (
        "frontier-min-damping",
        ["frontier", "--codesign", "b_hip", "--min-damping", "inf", "--no-survey"],
        "--min-damping",
    ),
    ("frontier-recovery", ["frontier", "--recovery", "nan", "--no-survey"], "--recovery"),
    ("frontier-profile", ["frontier", "--profile", "fastest"], "--profile"),
    ("frontier-start-missing", ["frontier", "--start", "{ws}/nope.json"], "nope.json"),
    ("frontier-start-list", ["frontier", "--start", "{ws}/list.json"], "list.json"),
    ("frontier-start-profile", ["frontier", "--start", "{ws}/paper_gait.json", "--caps", "20"], "paper"),
    ("frontier-out-dir", ["frontier", "--caps", "20", "--out", "{ws}/adir"], "adir"),
    # passive: --grid, options, --out
    *_files(["passive", "--out", "{ws}/o"], "--grid", names=BAD_FILES),
    ("passive-vref", [*PAS, "--vref", "-1"], "--vref"),
    ("passive-profile", [*PAS, "--profile", "fastest"], "--profile"),
    ("passive-jobs", [*PAS, "--jobs", "0"], "--jobs"),
    ("passive-jobs-text", [*PAS, "--jobs", "two"], "--jobs"),
    ("passive-scheduler", [*PAS, "--scheduler", " "], "--scheduler"),
    *_outs(PAS),
    # robustness: --policy, options, --out
    *_files([*ROB, "--out", "{ws}/o"], "--policy", names=BAD_POLICIES),
    ("robustness-jobs", [*ROB, "--jobs", "0", "--policy", "none"], "--jobs"),
    ("robustness-scheduler", [*ROB, "--scheduler", " ", "--policy", "none"], "--scheduler"),
    *_outs([*ROB, "--policy", "none"]),
    ("robustness-profile-unknown", [*ROB, "--profile", "fastest", "--policy", "none"], "--profile"),
    ("robustness-gait-missing", [*ROB, "--gait", "{ws}/nope.json"], "nope.json"),
    ("robustness-gait-list", [*ROB, "--gait", "{ws}/list.json"], "list.json"),
    ("robustness-gait-profile", [*ROB, "--profile", "realisable", "--gait", "{ws}/paper_gait.json"], "paper"),
    ("robustness-gait-rl", [*ROB, "--gait", "{ws}/paper_gait.json", "--controllers", "lqr,rl"], "--controllers"),
    (
        "robustness-policy-other-profile",
        [*ROB, "--profile", "realisable", "--policy", str(SHIPPED_POLICY)],
        "belongs to profile 'paper'",
    ),
    # encoder: options, --gait, --out (a .pt file)
    ("encoder-states", ["encoder", "--states", "5", "--out", "{ws}/e.pt"], "--states"),
    ("encoder-seed", ["encoder", "--seed", "-1", "--out", "{ws}/e.pt"], "--seed"),
    ("encoder-epochs", ["encoder", "--epochs", "0", "--out", "{ws}/e.pt"], "--epochs"),
    ("encoder-profile-unknown", ["encoder", "--profile", "fastest", "--out", "{ws}/e.pt"], "--profile"),
    ("encoder-out-suffix", ["encoder", "--out", "{ws}/e.json"], "e.json"),
    ("encoder-out-under-file", ["encoder", "--out", "{ws}/file/e.pt"], "file/e.pt"),
    *_files(["encoder", "--out", "{ws}/e.pt"], "--gait", names=BAD_FILES),
    ("encoder-gait-other-profile", ["encoder", "--profile", "realisable", "--gait", "{ws}/paper_gait.json"], "paper"),
    # basins: --controllers, options, --out
    ("basins-controller-unknown", [*BAS, "--controllers", "open-loop,frobnicator"], "frobnicator"),
    ("basins-controller-empty", [*BAS, "--controllers", "lqr,"], "--controllers"),
    ("basins-controller-missing-file", [*BAS, "--controllers", "{ws}/missing.pt"], "missing.pt"),
    ("basins-controller-bad-file", [*BAS, "--controllers", "{ws}/text.pt"], "text.pt"),
    (
        "basins-policy-other-profile",
        [*BAS, "--profile", "realisable", "--controllers", str(SHIPPED_POLICY)],
        "belongs to profile 'paper'",
    ),
    ("basins-samples-negative", [*BAS, "--samples", "-5"], "--samples"),
    ("basins-samples-text", [*BAS, "--samples", "many"], "--samples"),
    ("basins-seed-negative", [*BAS, "--seed", "-1"], "--seed"),
    ("basins-jobs", [*BAS, "--jobs", "0"], "--jobs"),
    ("basins-profile-unknown", [*BAS, "--profile", "fastest"], "--profile"),
    ("basins-gait-missing", [*BAS, "--gait", "{ws}/nope.json"], "nope.json"),
    ("basins-gait-list", [*BAS, "--gait", "{ws}/list.json"], "list.json"),
    ("basins-gait-profile", [*BAS, "--profile", "realisable", "--gait", "{ws}/paper_gait.json"], "paper"),
    ("basins-gait-rl", [*BAS, "--gait", "{ws}/paper_gait.json", "--controllers", "lqr,rl"], "--controllers"),
    *_outs([*BAS, "--controllers", "open-loop"]),
    # train: --config, --warm-start, options, --out (the run directory: no manifest)
    *_files(["train", "--out", "{ws}/run"], "--config", names=BAD_FILES),
    *_files(["train", "--out", "{ws}/run"], "--warm-start", names=(*BAD_FILES, "noimpact.json")),
    ("train-phases", ["train", "--out", "{ws}/run", "--phases", "1,x"], "--phases"),
    ("train-phases-empty", ["train", "--out", "{ws}/run", "--phases", ","], "--phases"),
    ("train-strides", ["train", "--out", "{ws}/run", "--strides", "0"], "--strides"),
    ("train-seed", ["train", "--out", "{ws}/run", "--seed", "x"], "--seed"),
    ("train-seeds-text", ["train", "--out", "{ws}/run", "--seeds", "x"], "--seeds"),
    ("train-seeds-repeat", ["train", "--out", "{ws}/run", "--seeds", "0-2,1"], "--seeds"),
    ("train-seeds-negative", ["train", "--out", "{ws}/run", "--seeds=-1"], "--seeds"),
    ("train-seeds-descending", ["train", "--out", "{ws}/run", "--seeds", "4-2"], "--seeds"),
    ("train-seeds-empty", ["train", "--out", "{ws}/run", "--seeds", ","], "--seeds"),
    ("train-seeds-and-seed", ["train", "--out", "{ws}/run", "--seeds", "0-1", "--seed", "2"], "--seeds"),
    ("train-jobs", ["train", "--out", "{ws}/run", "--seeds", "0-1", "--jobs", "0"], "--jobs"),
    ("train-scheduler", ["train", "--out", "{ws}/run", "--seeds", "0-1", "--scheduler", " "], "--scheduler"),
    *_outs(["train"], folder=False),
    ("train-profile-unknown", ["train", "--profile", "fastest", "--out", "{ws}/run"], "--profile"),
    ("evaluate-profile-unknown", ["evaluate", "--profile", "fastest"], "--profile"),
    ("evaluate-profile-file-bad", ["evaluate", "--profile", "{ws}/list.json"], "list.json"),
    (
        "evaluate-policy-other-profile",
        ["evaluate", str(SHIPPED_POLICY), "--profile", "realisable"],
        "belongs to profile 'paper'",
    ),
    # evaluate: POLICY, options, --out (a file)
    *_files(["evaluate"], "", names=BAD_POLICIES),
    ("evaluate-strides", ["evaluate", "--strides", "0"], "--strides"),
    ("evaluate-vref", ["evaluate", "--vref", "-1"], "--vref"),
    ("evaluate-out-dir", ["evaluate", "--out", "{ws}/adir"], "adir"),
    ("evaluate-out-under-file", ["evaluate", "--out", "{ws}/file/e.json"], "file/e.json"),
    # report: options, --out
    ("report-jobs", ["report", "--jobs", "0", "--out", "{ws}/rep"], "--jobs"),
    *_outs(["report"]),
    # export: outputs, options
    ("export-profile", ["export", "--mjcf", "{ws}/leg.xml", "--profile", "{ws}/list.json"], "list.json"),
    ("export-nothing", ["export"], "--mjcf"),
    ("export-mjcf-dir", ["export", "--mjcf", "{ws}/adir"], "adir"),
    ("export-mjcf-under-file", ["export", "--mjcf", "{ws}/file/leg.xml"], "file/leg.xml"),
    ("export-urdf-missing-folder", ["export", "--urdf", "{ws}/nowhere/leg.urdf"], "nowhere"),
    ("export-same-file", ["export", "--mjcf", "{ws}/a.xml", "--urdf", "{ws}/a.xml"], "a.xml"),
    ("export-timestep", ["export", "--mjcf", "{ws}/a.xml", "--timestep", "0"], "timestep"),
    ("export-timestep-text", ["export", "--mjcf", "{ws}/a.xml", "--timestep", "soon"], "--timestep"),
    # derive has no inputs: only its options
    ("derive-unknown-option", ["derive", "--frobnicate"], "--frobnicate"),
    ("unknown-command", ["frobnicate"], "frobnicate"),
]


def snapshot(root: Path) -> dict[str, object]:
    """Every path under ``root``: a folder, or a file's (mtime_ns, sha256)."""
    tree: dict[str, object] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        tree[rel] = "dir" if p.is_dir() else (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return tree


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ws = tmp_path_factory.mktemp("contract")
    _workspace(ws)
    return ws


def test_the_table_is_big_enough() -> None:
    assert len(CASES) >= 60 and len({name for name, _, _ in CASES}) == len(CASES)


@pytest.mark.parametrize(("args", "needle"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_error_line_and_writes_nothing(
    workspace: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], needle: str
) -> None:
    monkeypatch.chdir(workspace)  # relative default outputs would land here, and be seen
    before = snapshot(workspace)
    res = CliRunner().invoke(app, [a.format(ws=workspace) for a in args])
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert needle in lines[0], lines[0]
    assert "Traceback" not in res.stderr + res.stdout
    assert snapshot(workspace) == before, "nothing in the workspace is written or changed"


# ---- interrupted and repeated writes --------------------------------------------------------------


def simulate(config: Path, out: Path, *extra: str):
    return CliRunner().invoke(app, ["simulate", str(config), "--out", str(out), "--quiet", *extra])


@pytest.mark.parametrize(
    ("error", "code", "needle"),
    [(KeyboardInterrupt, 130, "interrupted"), (OSError(28, "No space left"), 2, "cannot write")],
)
def test_a_run_that_fails_mid_write_leaves_the_previous_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: BaseException, code: int, needle: str
) -> None:
    config = tmp_path / "drop.toml"
    config.write_text('kind = "drop"\n' + DROP)
    out = tmp_path / "out"
    assert simulate(config, out, "--format", "csv").exit_code == 0
    before = snapshot(out)
    assert json.loads((out / MANIFEST).read_text())["files"] == [
        "frames.png",
        "grf.png",
        "states.png",
        "trajectory.csv",
    ]

    def fail(*args: object, **kwargs: object) -> None:  # after trajectory.npz and frames.png are written
        raise error

    monkeypatch.setattr(leg_figures, "states_figure", fail)
    res = simulate(config, out)
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], res.stderr
    assert snapshot(out) == before, "the previous complete output is intact, no partial or new file"
    assert not list(out.glob(f"{STAGING}*"))


def test_a_rerun_replaces_the_previous_run_and_removes_its_stale_files(tmp_path: Path) -> None:
    strides = tmp_path / "hop.toml"
    strides.write_text(
        'kind = "strides"\n[strides]\nimpact_state = [-1.3208, -0.35, 0.0, 0.0, 1.0, -0.5]\n'
        "theta = [180.0, 1400.0, 2000.0, 3000.0, 0.05, 0.1]\ncount = 1\n"
    )
    drop = tmp_path / "drop.toml"
    drop.write_text('kind = "drop"\n' + DROP)
    out = tmp_path / "out"
    assert simulate(strides, out, "--format", "csv").exit_code == 0
    assert (out / "strides.csv").is_file()
    (out / f"{STAGING}999999999").mkdir()  # a staging folder of a killed run
    (out / f"{STAGING}999999999" / "trajectory.csv").write_text("partial")
    res = simulate(drop, out, "--format", "csv")
    assert res.exit_code == 0, res.output
    assert not (out / "strides.csv").exists(), "the drop leaves no stale strides.csv"
    assert not list(out.glob(f"{STAGING}*")), "stale staging folders are removed"
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "simulate" and manifest["options"]["config"] == str(drop)
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, *manifest["files"]])


def test_overwrite_clears_the_old_outputs_and_leaves_foreign_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputFolder(out, "passive") as folder:
        (folder.stage / "designs.csv").write_text("x\n")
        (folder.stage / "sub").mkdir()
        (folder.stage / "sub" / "fig.png").write_bytes(b"png")
        folder.commit()
    (out / "mine.txt").write_text("keep me\n")
    with pytest.raises(OutputError, match="sebic passive"):
        OutputFolder(out, "simulate")
    with OutputFolder(out, "simulate", overwrite=True) as folder:
        (folder.stage / "trajectory.npz").write_bytes(b"npz")
        folder.commit()
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [MANIFEST, "mine.txt", "trajectory.npz"]
    with pytest.raises(OutputError, match="mine.txt"):
        OutputFolder(out, "simulate")  # a foreign file is refused without --overwrite, and kept with it
    # a folder this run creates and does not commit to is removed again
    with OutputFolder(tmp_path / "new", "simulate") as folder:
        (folder.stage / "x").write_text("x")
    assert not (tmp_path / "new").exists()
