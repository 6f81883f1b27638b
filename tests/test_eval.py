"""The eval CLI's outputs, determinism across workers, checks, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cacda_bench.eval.__main__ import main

ROOT = Path(__file__).resolve().parents[1]


def test_eval_writes_its_outputs_and_passes_the_ci_check(tmp_path: Path) -> None:
    out = tmp_path / "e"
    rc = main(["scene2", "--trials", "2", "--methods", "nh-orca", "--out", str(out), "--workers", "2",
               "--quiet", "--check", str(ROOT / "experiments/ci/nh_orca_scene2.yaml")])
    assert rc == 0
    res = json.loads((out / "results.json").read_text())
    r = res["methods"]["nh-orca"]
    assert {"anc", "time", "jerk", "jerk_3d", "jerk_xy", "success_rate", "trials", "lp3_fallbacks",
            "clipped_commands"} <= set(r)
    assert len(r["trials"]) == 2 and set(r["trials"][0]) >= {
        "seed", "collisions", "uav_uav", "uav_obstacle", "uav_static_obstacle", "contacts", "arrival_times",
        "time", "jerk", "lp3_fallbacks", "clipped_commands"}
    # the planner's record is summed over the trials (scene 2's moving cylinder makes LP2 infeasible)
    assert r["lp3_fallbacks"] == sum(t["lp3_fallbacks"] for t in r["trials"]) > 0
    for f in ("results.md", "config.json", "trajectories_nh-orca.png"):
        assert (out / f).is_file()


def test_results_are_the_same_bytes_whatever_the_workers(tmp_path: Path) -> None:
    outs = []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        assert main(["scene1", "--trials", "2", "--methods", "nh-orca", "--out", str(out),
                     "--workers", str(w), "--quiet"]) == 0
        outs.append((out / "results.json").read_bytes())
    assert outs[0] == outs[1]


def test_failed_check_names_what_fell_outside(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    check = tmp_path / "c.yaml"
    check.write_text("methods:\n  nh-orca:\n    time: {max: 1.0}\n")
    rc = main(["scene2", "--trials", "1", "--methods", "nh-orca", "--out", str(tmp_path / "o"),
               "--workers", "1", "--quiet", "--check", str(check)])
    assert rc == 1
    assert "nh-orca.time" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "message"), [
    (["nowhere"], "unknown scene 'nowhere'"),
    (["scene2", "--trials", "0"], "--trials must be >= 1"),
    (["scene2", "--seed", "-1"], "--seed must be >= 0 (trial i flies seed S + i), got -1"),
    (["scene2", "--rerun", "serve"],
     "--rerun serve: the viewer shows the trials' Rerun logs; add --log rerun"),
    (["scene2", "--log", "mcap", "--rerun", "spawn"],
     "--rerun spawn: the viewer shows the trials' Rerun logs"),
    (["scene2", "--log-full-scans"],
     "--log-full-scans: it sets what the logs hold; add --log mcap and/or rerun"),
    (["scene2", "--address", "10.0.0.1:6379"],
     "--address 10.0.0.1:6379: a Ray cluster's address, for --backend ray"),
    (["scene2", "--methods", "magic"], "unknown method 'magic'"),
    (["scene2", "--methods", "nh-orca", "--out", "/proc/forbidden"], "not writable"),
    (["scene2", "--methods", "nh-orca,nh-orca"], "--methods: nh-orca given more than once"),
    (["scene2", "--methods", "nh-orca", "nh-orca,cacda-crl"], "--methods: nh-orca given more than once"),
    (["scene2", "--methods", "nh-orca,magic"], "unknown method 'magic'"),
    (["scene2", "--rerun", "serve", "--rerun-web-port", "70000"],
     "--rerun-web-port 70000: expected a TCP port"),
    (["scene2", "--rerun", "connect", "--rerun-port", "0"], "--rerun-port 0: expected a TCP port in 1-65535"),
    (["family:swap", "--seeds", "0-4", "--trials", "5"],
     "--trials 5: a family flies one trial of each method per seed of --seeds (5 here)"),
    (["scene2", "--methods", "cacda-crl", "--check", "experiments/ci/nh_orca_scene2.yaml"],
     "bands for nh-orca, which this run does not fly"),
])
def test_bad_input_exits_2_before_simulating(args: list[str], message: str,
                                             capsys: pytest.CaptureFixture) -> None:
    assert main([*args, "--quiet"]) == 2
    assert message in capsys.readouterr().err


def test_malformed_check_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    check = tmp_path / "c.yaml"
    check.write_text("methods:\n  nh-orca:\n    speed: {max: 1}\n")
    assert main(["scene2", "--methods", "nh-orca", "--check", str(check), "--quiet",
                 "--out", str(tmp_path / "o")]) == 2
    assert "unknown metric" in capsys.readouterr().err


def test_a_missing_or_changed_shipped_actor_is_refused_naming_it(tmp_path: Path, monkeypatch,
                                                                  capsys: pytest.CaptureFixture) -> None:
    import hashlib
    import shutil

    import cacda_bench.policies.learned as learned

    src = learned.SHIPPED_DIR
    monkeypatch.setattr(learned, "SHIPPED_DIR", tmp_path)
    args = ["scene2", "--methods", "cacda-crl", "--quiet", "--out", str(tmp_path / "o")]
    assert main(args) == 2
    assert f"{tmp_path / learned.SUMS}: cannot read" in capsys.readouterr().err
    shutil.copy(src / learned.SUMS, tmp_path / learned.SUMS)
    assert main(args) == 2
    assert f"{tmp_path / 'cacda-crl.pt'}: the shipped cacda-crl actor is missing" in capsys.readouterr().err
    data = (src / "cacda-crl.pt").read_bytes()
    (tmp_path / "cacda-crl.pt").write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    assert main(args) == 2
    assert "differs from SHA256SUMS's" in capsys.readouterr().err
    (tmp_path / "cacda-crl.pt").write_bytes(data)
    assert learned.default_checkpoint("cacda-crl") == tmp_path / "cacda-crl.pt"
    assert hashlib.sha256(data).hexdigest() == learned.shipped_sums()["cacda-crl.pt"]


def test_ray_backend_gives_the_same_bytes(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    outs = []
    for extra in (["--backend", "ray"], ["--workers", "1"]):
        out = tmp_path / extra[-1]
        assert main(["scene1", "--trials", "2", "--methods", "nh-orca", "--out", str(out), "--quiet",
                     *extra]) == 0
        outs.append((out / "results.json").read_bytes())
    assert outs[0] == outs[1]


def test_ctrl_c_writes_the_completed_trials_marked_partial(tmp_path: Path) -> None:
    import re
    import signal
    import subprocess
    import sys
    import threading
    import time

    out = tmp_path / "p"
    # a Ctrl-C reaches the eval as the default SIGINT: a suite started in the background (`cmd &`) hands
    # its children SIGINT ignored, which Python then keeps ignored
    p = subprocess.Popen([sys.executable, "-m", "cacda_bench.eval", "scene3", "--trials", "50", "--methods",
                          "nh-orca", "--workers", "1", "--out", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert p.stderr is not None
    err = bytearray()

    def read_stderr() -> None:
        assert p.stderr is not None
        while chunk := p.stderr.read1(256):
            err.extend(chunk)

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    # interrupt once the progress bar shows a finished trial (a scene-3 trial takes seconds, so far
    # from all 50), however loaded the machine is
    deadline = time.monotonic() + 600.0
    while not re.search(rb"\b[1-9][0-9]*/50\b", bytes(err)) and time.monotonic() < deadline:
        assert p.poll() is None, bytes(err).decode(errors="replace")
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=120) == 130
    reader.join(timeout=10)
    assert b"interrupted: writing the completed trials, marked partial" in bytes(err)
    res = json.loads((out / "results.json").read_text())
    assert res["partial"] is True
    assert 0 < len(res["methods"]["nh-orca"]["trials"]) < 50


def _policy(tmp: Path, name: str, **over) -> Path:
    import torch

    from cacda_bench.policies.network import ActorCritic

    torch.manual_seed(0)
    m = ActorCritic(lidar=True, sigma=0.3)
    ck = {"method": name, "stage": "stage2", "network": m.describe(), "comm": name != "ppo-nc",
          "actor": m.actor.state_dict(), "samples": 8000, "iteration": 1, "stage_budget": 16000,
          "stage_samples": 8000, "finished": False, "selected": {"iteration": 1, "samples": 8000}} | over
    path = tmp / f"{name}_{len(over)}.pt"
    torch.save(ck, path)
    return path


@pytest.mark.parametrize(("over", "message"), [
    ({"method": "ppo-nc"}, "a policy of method 'ppo-nc', not 'cacda-crl'"),
    ({"stage": "stage1"}, "a stage1 policy"),
    ({"samples": 0}, "untrained network"),
    ({"network": {"arch_version": 1, "lidar": True, "sigma": 0.3}}, "is not the full network of version"),
    ({"model": {}, "opt_pi": {}}, "a training checkpoint (the trainer's state), not a policy: fly its "
                                  "run's selected.pt or policy.pt"),
])
def test_a_mismatched_policy_file_is_refused_naming_it(tmp_path: Path, over: dict, message: str,
                                                       capsys: pytest.CaptureFixture) -> None:
    f = _policy(tmp_path, "cacda-crl", **over)
    assert main(["scene1", "--methods", "cacda-crl", "--policy", f"cacda-crl={f}", "--quiet",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and message in err
    assert not (tmp_path / "o" / "results.json").exists()


@pytest.mark.parametrize("item", ["cacda-crl", "nh-orca=x.pt", "magic=x.pt", "cacda-crl="])
def test_bad_policy_option(tmp_path: Path, item: str, capsys: pytest.CaptureFixture) -> None:
    assert main(["scene1", "--policy", item, "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert f"--policy {item}: expected METHOD=FILE" in capsys.readouterr().err


def test_unreadable_policy_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "junk.pt"
    f.write_bytes(b"not a torch file")
    assert main(["scene1", "--methods", "ppo-nc", "--policy", f"ppo-nc={f}", "--quiet",
                 "--out", str(tmp_path / "o")]) == 2
    assert f"{f}: not a readable policy checkpoint" in capsys.readouterr().err


def test_a_learned_policy_trial_records_which_network_flew(tmp_path: Path) -> None:
    import hashlib

    f = _policy(tmp_path, "ppo-nc")
    out = tmp_path / "o"
    assert main(["scene1", "--trials", "1", "--methods", "ppo-nc", "--policy", f"ppo-nc={f}",
                 "--workers", "1", "--quiet", "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    info = cfg["policies"]["ppo-nc"]
    assert info["sha256"] == hashlib.sha256(f.read_bytes()).hexdigest()
    assert info["samples"] == 8000 and info["comm"] is False
    md = (out / "results.md").read_text()
    assert "training unfinished: 8,000 of its stage's 16,000 samples" in md
    res = json.loads((out / "results.json").read_text())
    assert len(res["methods"]["ppo-nc"]["trials"]) == 1


def test_the_main_job_flies_every_shipped_policy(tmp_path: Path) -> None:
    """README's main job (`eval scene2`, all four methods) runs on the policies in the repo."""
    from cacda_bench.eval.runner import ALL_METHODS
    from cacda_bench.policies.learned import default_checkpoint

    out = tmp_path / "main"
    assert main(["scene2", "--trials", "1", "--quiet", "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert set(res["methods"]) == set(ALL_METHODS)
    for m, info in res["policies"].items():
        # results.json and .md name the file by its place in the package, not this machine's path
        shown = Path("cacda_bench/policies/shipped") / default_checkpoint(m).name
        assert info["path"] == str(shown) and info["samples"] > 0
        assert len(res["methods"][m]["trials"]) == 1
        assert f"`{shown}`" in (out / "results.md").read_text()


def test_a_scene_file_flies_as_written_and_is_recorded_by_path_and_hash(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import hashlib

    from cacda_bench.paths import scenes_dir

    text = (scenes_dir() / "scene1_v1.yaml").read_text()
    mine = tmp_path / "myswap_v3.yaml"
    mine.write_text(text.replace("name: scene1", "name: myswap").replace("version: 1", "version: 3")
                    .replace("time_limit: 60.0", "time_limit: 5.0"))
    out = tmp_path / "o"
    assert main([str(mine), "--trials", "1", "--methods", "nh-orca", "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["scene"] == "myswap_v3"
    digest = hashlib.sha256(mine.read_bytes()).hexdigest()
    assert res["scene_file"] == {"path": str(mine.resolve()), "sha256": digest}
    assert json.loads((out / "config.json").read_text())["scene_file"] == res["scene_file"]
    trial = res["methods"]["nh-orca"]["trials"][0]
    assert trial["success_rate"] == 0.0  # 5 s is too short for the 12 m legs that scene1 flies in 60
    # no arrival: the time is undefined, written as JSON's null (strict JSON), read back as NaN
    import math

    import orjson

    from cacda_bench.eval.report import read_results

    for f in ("results.json", "config.json", "timing.json"):
        orjson.loads((out / f).read_bytes())  # a strict parser reads every file
    assert trial["time"] is None and math.isnan(read_results(out / "results.json")["methods"]["nh-orca"]
                                                ["trials"][0]["time"])
    bad = tmp_path / "jumbo_v1.yaml"
    bad.write_text(text.replace("name: scene1", "name: jumbo").replace("vehicle: iris", "vehicle: boeing747"))
    assert main([str(bad), "--methods", "nh-orca", "--out", str(tmp_path / "b"), "--quiet"]) == 2
    assert f"{bad}:11: field 'vehicle': unknown vehicle 'boeing747'" in capsys.readouterr().err
    assert not (tmp_path / "b" / "config.json").exists()


def _start_eval(out: Path, *extra: str) -> tuple[object, bytearray]:
    """eval of 12 scene-3 NH-ORCA trials on two workers with MCAP logs; returns once a trial finished."""
    import re
    import signal
    import subprocess
    import sys
    import threading
    import time

    p = subprocess.Popen([sys.executable, "-m", "cacda_bench.eval", "scene3", "--trials", "12", "--methods",
                          "nh-orca", "--workers", "2", "--log", "mcap", "--out", str(out), *extra],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    err = bytearray()

    def read() -> None:
        assert p.stderr is not None
        while chunk := p.stderr.read1(256):
            err.extend(chunk)

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + 600.0
    while not re.search(rb"\b[1-9][0-9]*/12\b", bytes(err)) and time.monotonic() < deadline:
        assert p.poll() is None, bytes(err).decode(errors="replace")
        time.sleep(0.1)
    return p, err


@pytest.mark.parametrize(("sig", "code", "backend"), [("SIGINT", 130, "local"), ("SIGTERM", 143, "local"),
                                                     ("SIGINT", 130, "ray"), ("SIGTERM", 143, "ray")])
def test_a_stop_signal_keeps_the_finished_trials_and_closes_every_log(tmp_path: Path, sig: str,
                                                                       code: int, backend: str) -> None:
    import signal

    from mcap.reader import make_reader

    if backend == "ray":
        pytest.importorskip("ray")
    out = tmp_path / "o"
    p, err = _start_eval(out, "--backend", backend)
    p.send_signal(getattr(signal, sig))  # type: ignore[attr-defined]
    assert p.wait(timeout=120) == code, bytes(err).decode(errors="replace")  # type: ignore[attr-defined]
    res = json.loads((out / "results.json").read_text())
    assert res["partial"] is True and 0 < len(res["methods"]["nh-orca"]["trials"]) < 12
    logs = sorted((out / "logs").glob("*.mcap"))
    assert len(logs) > len(res["methods"]["nh-orca"]["trials"])  # the ones in flight wrote logs too
    for f in logs:  # each closed with its summary, read in full by the standard reader
        with open(f, "rb") as fh:
            reader = make_reader(fh)
            assert reader.get_summary() is not None, f
            assert sum(1 for _ in reader.iter_messages()) > 0
    assert b"Traceback" not in bytes(err)


def test_the_workers_end_by_themselves_when_eval_is_killed(tmp_path: Path) -> None:
    import os
    import signal
    import time

    p, _ = _start_eval(tmp_path / "o")
    pid = p.pid  # type: ignore[attr-defined]
    kids = [int(d) for d in os.listdir("/proc") if d.isdigit()
            and Path(f"/proc/{d}/stat").exists() and _ppid(int(d)) == pid]
    assert kids
    os.kill(pid, signal.SIGKILL)
    p.wait()  # type: ignore[attr-defined]
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.05)
    assert not any(_alive(k) for k in kids)


def test_the_ray_workers_trials_end_by_themselves_when_eval_is_killed(tmp_path: Path) -> None:
    import os
    import signal
    import time

    pytest.importorskip("ray")
    p, _ = _start_eval(tmp_path / "o", "--backend", "ray")

    def flying() -> list[int]:  # Ray names a worker's process by the task it runs
        return [int(d) for d in os.listdir("/proc") if d.isdigit() and _cmdline(int(d)).startswith(
            "ray::_run_for_ray")]

    deadline = time.monotonic() + 30
    while not flying() and time.monotonic() < deadline:  # between two trials, a worker is idle
        time.sleep(0.01)
    assert flying()
    os.kill(p.pid, signal.SIGKILL)  # type: ignore[attr-defined]
    p.wait()  # type: ignore[attr-defined]
    # a trial ends at its next policy step (1.5 s measured with three training runs on the 2 cores); a
    # worker still being handed its task is Ray's to end, which it does as its cluster goes down
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(_alive(k) for k in flying()):
        time.sleep(0.05)
    assert not [k for k in flying() if _alive(k)]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


def _ppid(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return -1


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize(("old", "new", "message"), [
    (b"time_limit: 60.0", b"time_limit: 60.0\ntime_limit: 5.0", "field 'time_limit': given twice"),
    (b"time_limit: 60.0", b"time_limit: 1.0e+12", "beyond the bench's limit of 3600 s"),
    (b"{start: [6.0, 0.0]", b"{start: [6.0e3, 0.0]", "beyond the bench's world of 500 m"),
    (b"altitude: 2.0", b"altitude: \xff", "not UTF-8 text"),
])
def test_bad_scene_files_are_refused_naming_file_and_problem(
        tmp_path: Path, old: bytes, new: bytes, message: str, capsys: pytest.CaptureFixture) -> None:
    from cacda_bench.paths import scenes_dir

    f = tmp_path / "scene1_v1.yaml"
    f.write_bytes((scenes_dir() / "scene1_v1.yaml").read_bytes().replace(old, new))
    assert main([str(f), "--methods", "nh-orca", "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and message in err


def test_yaml_1_2_floats_are_read() -> None:
    import tempfile

    from cacda_bench.model.scene import load_scene
    from cacda_bench.paths import scenes_dir

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "scene1_v1.yaml"
        text = (scenes_dir() / "scene1_v1.yaml").read_text()
        f.write_text(text.replace("time_limit: 60.0", "time_limit: 1.2e3"))
        assert load_scene(f).time_limit == 1200.0


def test_out_refuses_an_earlier_runs_folder_unless_forced_and_force_touches_only_outputs(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    args = ["scene1", "--trials", "1", "--methods", "nh-orca", "--workers", "1", "--quiet", "--out", str(out)]
    assert main(args) == 0
    first = (out / "results.json").read_bytes()
    assert main(args) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "results.json").read_bytes() == first  # nothing lost
    assert main([*args, "--force"]) == 0 and (out / "results.json").read_bytes() == first
    (out / "notes.txt").write_text("mine")
    assert main([*args, "--force"]) == 2
    assert "notes.txt" in capsys.readouterr().err and (out / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_counts_the_simulated_seconds_flown(tmp_path: Path, workers: int,
                                                     capfd: pytest.CaptureFixture) -> None:
    """Beside the trial count, a line of simulated seconds: it ends at the trials' summed durations
    (each trial ends when its last UAV arrives); --quiet prints neither."""
    import re

    out = tmp_path / "p"
    assert main(["scene2", "--trials", "2", "--methods", "nh-orca", "--out", str(out), "--workers",
                 str(workers)]) == 0
    err = capfd.readouterr().err.replace("\r", "\n")
    shown = [float(v) for v in re.findall(r"simulated: (\d+) s", err)]
    trials = json.loads((out / "results.json").read_text())["methods"]["nh-orca"]["trials"]
    flown = sum(max(t["arrival_times"]) for t in trials)
    assert shown and abs(shown[-1] - flown) <= 1.0
    assert main(["scene2", "--trials", "1", "--methods", "nh-orca", "--out", str(tmp_path / "q"),
                 "--quiet"]) == 0
    assert "simulated" not in capfd.readouterr().err


def test_the_ray_backend_without_ray_is_refused_before_out_is_touched(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ray" else real(name, *a))
    out = tmp_path / "o"
    assert main(["scene1", "--methods", "nh-orca", "--backend", "ray", "--quiet", "--out", str(out)]) == 2
    assert "--backend ray needs Ray: pip install 'cacda_bench[ray]'" in capsys.readouterr().err
    assert not out.exists()  # a retry needs no --force
