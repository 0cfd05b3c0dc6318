"""magsonde: simulate and calibrate spinning-body magnetometers (ARL-MR-524).

Each function runs a magsonde library workflow with the GIL released and
returns its result; JSON documents are the CLI's, byte for byte.

Example::

    import magsonde
    cal = magsonde.calibrate("scenarios/data/arl-mr-524-table-2.csv",
                             sensor="inclined", outliers_average="manual:3,4")
    print(cal.calibration["sf_average"]["value"])   # 81.996...
"""

import os
from typing import Any, Callable, Literal, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__version__: str

__all__ = [
    "__version__",
    "InputError",
    "RuntimeFailure",
    "MagsondeWarning",
    "Calibration",
    "Summary",
    "Design",
    "Study",
    "Recording",
    "Record",
    "Figure",
    "calibrate",
    "read_recording",
    "simulate",
    "run",
    "design",
    "study",
]

_Path = Union[str, os.PathLike[str]]
_Scenario = Union[_Path, Mapping[str, Any]]
_Data = Union[_Path, Sequence[_Path], Mapping[str, Any], Any, "Recording"]

class InputError(ValueError):
    """Bad input: a file, column, option or value. The message is the CLI's,
    with options named as keyword arguments (``field=0`` for ``--field 0``).

    Example::

        try:
            magsonde.calibrate("missing.csv", sensor="inclined")
        except magsonde.InputError as e:
            print(e)   # cannot read missing.csv: No such file or directory ...
    """

class RuntimeFailure(RuntimeError):
    """A failure while doing valid work (a fit that did not converge).

    Example::

        try:
            magsonde.calibrate(data, sensor="inclined", outliers="huber", max_iter=2)
        except magsonde.RuntimeFailure as e:
            print(e)
    """

class MagsondeWarning(UserWarning):
    """A workflow's warning (issued with warnings.warn once the work is done).

    Example::

        import warnings
        warnings.simplefilter("error", magsonde.MagsondeWarning)
    """

@final
class Figure:
    """A figure's PNG or SVG bytes; a notebook shows it.

    Example::

        cal = magsonde.calibrate("table-2.csv", sensor="inclined", plots=True)
        cal.figures[0].save("fit.png")
    """

    @property
    def name(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def data(self) -> bytes: ...
    def _repr_png_(self) -> Optional[bytes]: ...
    def _repr_svg_(self) -> Optional[str]: ...
    def save(self, path: _Path) -> None: ...

class _Result:
    def to_json(self) -> str:
        """The JSON document exactly as the CLI writes it."""
    def to_dict(self) -> Any:
        """The JSON document as dicts and lists."""
    def keys(self) -> list[str]:
        """The document's top-level keys; each is an attribute."""
    @property
    def text(self) -> str:
        """The readable report the CLI prints."""
    @property
    def figures(self) -> list[Figure]: ...
    @property
    def report_html(self) -> Optional[str]: ...
    def __getattr__(self, name: str) -> Any: ...
    def _repr_html_(self) -> str: ...

@final
class Calibration(_Result):
    """A calibration: `magsonde calibrate --json`'s document as attributes.

    Example::

        cal = magsonde.calibrate({"angle_deg": a, "average": m, "amplitude": p},
                                 sensor="inclined")
        cal.calibration["ratio"]["ratio"]["value"]
    """

@final
class Summary(_Result):
    """A Monte Carlo run's summary; `to_json()` is summary.json.

    Example::

        s = magsonde.run("scenarios/bench/report-mc.toml", trials=2000, seed=1)
        s.rows[0]["mean"]
    """

    def to_csv(self) -> str:
        """summary.csv's text."""

@final
class Design(_Result):
    """An experiment design: `magsonde design --json`'s document.

    Example::

        d = magsonde.design(sensor="inclined", records=12, verify_trials=0)
        print(d)
    """

@final
class Study(_Result):
    """The discrepancy study: `to_json()` is the results document report.html
    embeds, `text` is report.md.

    Example::

        s = magsonde.study(trials=200)
        open("report.html", "w").write(s.report_html)
    """

@final
class Record:
    """One record's samples as float64 arrays.

    Example::

        r = magsonde.simulate("scenarios/example.toml").records[0]
        r.output.mean()
    """

    @property
    def id(self) -> str: ...
    @property
    def record(self) -> int: ...
    @property
    def angle_deg(self) -> float: ...
    @property
    def spin_hz(self) -> Optional[float]: ...
    @property
    def t_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def output(self) -> npt.NDArray[np.float64]: ...
    @property
    def roll_rad(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def ideal(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def filtered(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def noisy(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def clipped(self) -> Optional[npt.NDArray[np.bool_]]: ...
    @property
    def true_angle_deg(self) -> Optional[float]: ...
    def __len__(self) -> int: ...

@final
class Recording:
    """Records from lab files or a simulation.

    Example::

        rec = magsonde.read_recording(["rolloff-2hz.csv", "rolloff-5hz.csv"])
        magsonde.calibrate(rec, sensor="inclined")
    """

    @property
    def label(self) -> str: ...
    @property
    def records(self) -> list[Record]: ...
    @property
    def meta(self) -> Optional[Any]: ...
    def to_columns(self) -> dict[str, npt.NDArray[Any]]:
        """records.csv's columns as arrays (for calibrate or pandas)."""
    def __len__(self) -> int: ...

def calibrate(
    data: Optional[_Data] = None,
    *,
    sensor: Literal["inclined", "orthogonal"],
    mount_deg: float = 75.0,
    field: float = 0.46,
    reduce: Optional[str] = None,
    outliers: str = "none",
    outliers_average: Optional[str] = None,
    outliers_amplitude: Optional[str] = None,
    spin_hz: Optional[float] = None,
    conf_level: float = 0.95,
    rate_tolerance: float = 0.01,
    pool: bool = False,
    roll_offset_deg: Optional[float] = None,
    latency: str = "auto",
    max_iter: int = 50,
    accept_level_change: bool = False,
    keep_clipped: bool = False,
    manifest: Optional[_Path] = None,
    columns: Optional[str] = None,
    time_unit: Optional[str] = None,
    angle_unit: Optional[str] = None,
    delimiter: Optional[str] = None,
    name: Optional[str] = None,
    plots: bool = False,
    format: str = "png",
    budget: Optional[_Path] = None,
    threads: Optional[int] = None,
) -> Calibration:
    """Calibrate a sensor, as `magsonde calibrate` with the same options.

    `data` is a file, a list of files (a multi-rate recording), a table of
    columns (a dict of arrays, a pandas or polars DataFrame) or a Recording;
    or give `manifest` (a run sheet file,angle_deg,spin_hz). Files are read as
    streams: the files of a run sheet or of a list in parallel on `threads`
    threads (None: all cores), a large file in parts; the result is the same
    for any number.

    Example::

        cal = magsonde.calibrate("scenarios/data/arl-mr-524-table-2.csv",
                                 sensor="inclined", outliers_average="manual:3,4")
        cal.calibration["sf_amplitude"]["value"]   # 69.48...
    """

def read_recording(
    paths: Optional[Union[_Path, Sequence[_Path]]] = None,
    *,
    manifest: Optional[_Path] = None,
    columns: Optional[str] = None,
    time_unit: Optional[str] = None,
    angle_unit: Optional[str] = None,
    delimiter: Optional[str] = None,
) -> Recording:
    """Read time-series lab files or a run sheet, as `magsonde calibrate` does.

    Example::

        rec = magsonde.read_recording(manifest="runs.csv", columns="output=adc,t_s=t_ms")
    """

def simulate(
    scenario: _Scenario,
    *,
    seed: Optional[int] = None,
    trial: int = 0,
    force: bool = False,
) -> Recording:
    """Simulate a scenario's records (records.csv of `magsonde simulate`).

    Refused (ValueError) over `magsonde simulate`'s work or records.csv
    limits unless `force=True`.

    Example::

        rec = magsonde.simulate("scenarios/example.toml", seed=1)
        rec.records[0].filtered
    """

def run(
    scenario: _Scenario,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    figures: bool = False,
    format: str = "png",
    force: bool = False,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> Summary:
    """Run a scenario's Monte Carlo study, as `magsonde run`.

    Releases the GIL; Ctrl-C raises KeyboardInterrupt within a second;
    `progress(done, total)` is called about every 0.1 s or more.

    Example::

        s = magsonde.run("scenarios/bench/report-mc.toml", trials=2000, seed=1, threads=2)
        open("summary.json", "w").write(s.to_json())
    """

def design(
    *,
    scenario: Optional[_Scenario] = None,
    verify: Optional[Literal["record", "engine"]] = None,
    pilot_records: int = 1000,
    sensor: str = "inclined",
    mount_deg: float = 75.0,
    field: float = 0.46,
    records: Optional[int] = None,
    sigma: float = 0.5,
    lsb: float = 1.0,
    scale_factor: float = 82.0,
    bias: float = 88.77,
    sf_ratio: float = 0.97,
    interior: int = 3,
    curvature: float = 2.0,
    cutoff_hz: Optional[float] = None,
    mount_error_deg: Optional[float] = None,
    rate_lo: float = 0.3,
    rate_hi: float = 2.0,
    spin_hz: Optional[float] = None,
    verify_trials: Optional[int] = None,
    seed: int = 524,
    grid_step: float = 1.0,
    figures: bool = False,
    format: str = "png",
) -> Design:
    """Compute an experiment design, as `magsonde design`.

    Example::

        d = magsonde.design(sensor="inclined", records=12, verify_trials=0)
        d.to_dict()
    """

def study(
    *,
    trials: Optional[int] = None,
    full: bool = False,
    threads: Optional[int] = None,
    format: str = "png",
    progress: Optional[Callable[[int, int], Any]] = None,
) -> Study:
    """Run the discrepancy study, as `magsonde study`.

    Example::

        s = magsonde.study(trials=200)
        print(s.text[:400])
    """
