"""run, simulate and design against the CLI; GIL release, Ctrl-C, progress."""

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import magsonde

BENCH = "scenarios/bench/report-mc.toml"
EXAMPLE = "scenarios/example.toml"


@pytest.mark.parametrize("threads", [1, 2])
def test_summary_json_equals_the_cli(cli, tmp_path, threads):
    s = magsonde.run(BENCH, trials=1500, seed=11, threads=threads)
    out = tmp_path / "run"
    cli("run", BENCH, "--trials", "1500", "--seed", "11", "--threads", "1",
        "--no-plots", "--quiet", "--out", str(out))
    assert s.to_json() == (out / "summary.json").read_text()
    assert s.to_csv() == (out / "summary.csv").read_text()
    assert s.trials == 1500 and s.seed == 11
    ratio = [r for r in s.rows if r["quantity"] == "ratio"]
    assert ratio and 0.8 < ratio[0]["mean"] < 0.9
    assert "<table" in s._repr_html_()
    assert "ratio" in str(s)


def test_scenario_as_toml_text_and_dict():
    import tomllib  # Python 3.11+

    text = open(BENCH).read()
    a = magsonde.run(BENCH, trials=500, seed=3)
    b = magsonde.run(text, trials=500, seed=3)
    c = magsonde.run(tomllib.loads(text), trials=500, seed=3)
    assert a.rows == b.rows == c.rows


def test_run_errors():
    with pytest.raises(magsonde.InputError, match="trials=0"):
        magsonde.run(BENCH, trials=0)
    with pytest.raises(magsonde.InputError, match="cannot read no/such.toml"):
        magsonde.run("no/such.toml")
    with pytest.raises(magsonde.InputError, match="<string>"):
        magsonde.run("name = 'x'\n[sensor]\nbias = 'high'\n")
    with pytest.raises(magsonde.InputError, match="expected a path"):
        magsonde.run(12)
    with pytest.raises(magsonde.InputError, match="format=gif"):
        magsonde.run(BENCH, trials=10, format="gif")


def test_run_budget_refuses_a_huge_run():
    with pytest.raises(magsonde.InputError) as e:
        magsonde.run(BENCH, trials=10**12)
    message = str(e.value)
    assert "(`trials=N` or `monte_carlo.trials`)" in message, message
    assert message.endswith("or pass force=True to run it anyway"), message
    assert "--" not in message, message


def test_run_figures():
    s = magsonde.run(BENCH, trials=500, seed=1, figures=True)
    names = [f.name for f in s.figures]
    assert names and all(n.endswith(".png") for n in names)
    assert s.report_html is not None
    assert magsonde.run(BENCH, trials=500, seed=1).figures == []


def test_progress_callback():
    seen = []
    magsonde.run(BENCH, trials=20000, seed=1, threads=1,
                 progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1] == (20000, 20000)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_an_exception_in_the_callback_stops_the_run():
    def boom(done, total):
        raise ZeroDivisionError("stop")

    with pytest.raises(ZeroDivisionError):
        magsonde.run(BENCH, trials=200000, seed=1, progress=boom)


def test_the_gil_is_released_while_run_works():
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    th = threading.Thread(target=tick)
    magsonde.run(BENCH, trials=500, seed=1, threads=1)  # warm up
    th.start()
    t0 = time.monotonic()
    magsonde.run(BENCH, trials=20000, seed=1, threads=1)
    t1 = time.monotonic()
    done.set()
    th.join()
    during = [t for t in ticks if t0 < t < t1]
    # With the GIL held the other thread could not tick at all during the run.
    assert len(during) >= 10, (len(during), t1 - t0)


CTRL_C = """
import magsonde, sys
print("started", flush=True)
try:
    magsonde.run("scenarios/bench/report-mc.toml", trials=5_000_000, seed=1,
                 threads=int(sys.argv[1]), force=True)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
"""


@pytest.mark.parametrize("threads", [1, 2])
def test_ctrl_c_raises_keyboard_interrupt(threads):
    p = subprocess.Popen([sys.executable, "-c", CTRL_C, str(threads)],
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    t = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    waited = time.monotonic() - t
    assert out.strip() == "KeyboardInterrupt"
    # The run itself takes minutes; it stopped at the interrupt (measured: ~0.1-0.2 s).
    assert waited < 10, waited


def test_simulate_equals_the_cli(cli, tmp_path):
    rec = magsonde.simulate(EXAMPLE, seed=5)
    out = tmp_path / "sim"
    cli("simulate", EXAMPLE, "--seed", "5", "--out", str(out))
    data = np.genfromtxt(out / "records.csv", delimiter=",", names=True)
    assert len(rec) == len(np.unique(data["record"]))
    t = np.concatenate([r.t_s for r in rec.records])
    for col, get in [("output", "output"), ("ideal", "ideal"), ("filtered", "filtered"),
                     ("noisy", "noisy"), ("roll_rad", "roll_rad")]:
        mine = np.concatenate([getattr(r, get) for r in rec.records])
        assert np.array_equal(mine, data[col]), col
    assert np.array_equal(t, data["t_s"])
    clipped = np.concatenate([r.clipped for r in rec.records])
    assert np.array_equal(clipped, data["clipped"].astype(bool))
    meta = json.loads((out / "meta.json").read_text())
    assert rec.meta == meta
    assert rec.records[0].true_angle_deg is not None


def test_simulate_then_calibrate(cli, tmp_path):
    rec = magsonde.simulate(EXAMPLE, seed=2)
    out = tmp_path / "sim"
    cli("simulate", EXAMPLE, "--seed", "2", "--out", str(out))
    mine = magsonde.calibrate(rec, sensor="inclined")
    theirs = magsonde.calibrate(str(out / "records.csv"), sensor="inclined")
    assert mine.calibration == theirs.calibration


def test_simulate_refuses_a_huge_record():
    with pytest.raises(magsonde.InputError) as e:
        magsonde.simulate("tests/bad_inputs/scn_huge_record.toml")
    message = str(e.value)
    assert "records.csv would be about 2.250e13 bytes" in message, message
    assert "force=True" in message and "--" not in message, message


def test_simulate_errors():
    with pytest.raises(magsonde.InputError):
        magsonde.simulate("no/such.toml")
    with pytest.raises(OverflowError):
        magsonde.simulate(EXAMPLE, seed=-1)


def test_design_equals_the_cli(cli):
    d = magsonde.design(sensor="inclined", records=12, verify_trials=0)
    out = cli("design", "--sensor", "inclined", "--records", "12",
              "--verify-trials", "0", "--json").stdout
    assert d.to_json() == out
    assert d.records == 12
    assert "<table" in d._repr_html_()
    with pytest.raises(magsonde.InputError, match="sensor=sideways"):
        magsonde.design(sensor="sideways")
    with pytest.raises(magsonde.InputError, match="verify=maybe"):
        magsonde.design(verify="maybe")


def test_study_equals_the_cli(cli, tmp_path):
    s = magsonde.study(trials=3, format="svg", threads=2)
    out = tmp_path / "study"
    cli("study", "--trials", "3", "--format", "svg", "--threads", "2",
        "--quiet", "--out", str(out))
    assert s.text == (out / "report.md").read_text()
    assert s.report_html == (out / "report.html").read_text()
    on_disk = sorted(p.name for p in out.rglob("*.svg"))
    assert sorted(f.name for f in s.figures) == on_disk
    assert s.to_dict() == json.loads(s.to_json())
    assert "<table" in s._repr_html_()
    with pytest.raises(magsonde.InputError, match="trials=0"):
        magsonde.study(trials=0)
    with pytest.raises(magsonde.InputError, match="format=gif"):
        magsonde.study(format="gif")
