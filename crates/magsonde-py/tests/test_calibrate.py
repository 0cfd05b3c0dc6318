"""calibrate and read_recording against the report's numbers and the CLI."""

import csv
import json
import re
import warnings

import numpy as np
import pytest

import magsonde

TABLE2 = "scenarios/data/arl-mr-524-table-2.csv"
RATES = [f"scenarios/recorded/rolloff-{r}hz.csv" for r in (2, 5, 10, 20)]
LAB = "crates/magsonde-study/tests/data/rec_rolloff_lab/runs.csv"


def table2_columns(dtype=np.float64):
    with open(TABLE2) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows], dtype=dtype) for k in rows[0]}


def test_data_set_2_reproduces_the_report():
    cal = magsonde.calibrate(TABLE2, sensor="inclined", outliers_average="manual:3,4")
    c = cal.calibration
    # ARL-MR-524, data set 2: Sf_avg 82.00, Sf_amp 69.48, R 0.8474.
    assert round(c["sf_average"]["value"], 2) == 82.00
    assert round(c["sf_amplitude"]["value"], 2) == 69.48
    assert round(c["ratio"]["ratio"]["value"], 4) == 0.8474
    assert cal.input["kind"] == "reduced_table"
    assert cal.sf_average == c["sf_average"] and cal.ratio == c["ratio"]
    assert "Sf" in str(cal)


def test_to_json_equals_the_cli(cli):
    args = [TABLE2, "--sensor", "inclined", "--outliers", "bonferroni"]
    cal = magsonde.calibrate(TABLE2, sensor="inclined", outliers="bonferroni")
    assert cal.to_json() == cli("calibrate", *args, "--json").stdout
    assert cal.to_dict() == json.loads(cal.to_json())
    assert set(cal.keys()) == set(cal.to_dict())


def test_arrays_give_the_file_result():
    from_file = magsonde.calibrate(TABLE2, sensor="inclined", outliers_average="manual:3,4")
    cols = table2_columns()
    from_arrays = magsonde.calibrate(cols, sensor="inclined", outliers_average="manual:3,4")
    assert from_arrays.calibration == from_file.calibration
    assert from_arrays.input["file"] == "data"
    named = magsonde.calibrate(cols, sensor="inclined", name="ds2")
    assert named.input["file"] == "ds2"


def test_other_float_dtypes_and_strided_arrays_are_accepted():
    ref = magsonde.calibrate(table2_columns(), sensor="inclined").calibration
    cols32 = table2_columns(np.float32)
    c32 = magsonde.calibrate(cols32, sensor="inclined").calibration
    # float32 is converted exactly: the same as the float64 of the same values.
    widened = {k: v.astype(np.float64) for k, v in cols32.items()}
    assert c32 == magsonde.calibrate(widened, sensor="inclined").calibration
    assert abs(c32["sf_average"]["value"] - ref["sf_average"]["value"]) < 1e-4
    strided = {k: np.repeat(v, 2)[::2] for k, v in table2_columns().items()}
    assert not strided["average"].flags["C_CONTIGUOUS"]
    assert magsonde.calibrate(strided, sensor="inclined").calibration == ref
    lists = {k: list(v) for k, v in table2_columns().items()}
    assert magsonde.calibrate(lists, sensor="inclined").calibration == ref


def test_the_arrays_are_not_modified():
    cols = table2_columns()
    before = {k: v.copy() for k, v in cols.items()}
    magsonde.calibrate(cols, sensor="inclined")
    for k in cols:
        assert np.array_equal(cols[k], before[k])


def test_pandas_data_frame():
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(TABLE2)
    ref = magsonde.calibrate(TABLE2, sensor="inclined").calibration
    assert magsonde.calibrate(df, sensor="inclined").calibration == ref


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda c: c.update(angle_deg=c["angle_deg"].astype(np.int64)), "is not a float dtype"),
        (lambda c: c.update(average=np.vstack([c["average"]] * 2)), "2-D array"),
        (lambda c: c.update(average=c["average"][:-1]), "expected columns of one length"),
        (lambda c: c.pop("average"), "missing column `average`"),
        (lambda c: c["average"].__setitem__(2, np.nan), "data:3: column `average`: NaN is not a finite number"),
        (lambda c: c["amplitude"].__setitem__(4, -1.0), "data:5: column `amplitude`: -1 is negative"),
    ],
)
def test_bad_columns_are_refused(change, message):
    cols = table2_columns()
    change(cols)
    with pytest.raises(magsonde.InputError, match=message.replace("(", r"\(")):
        magsonde.calibrate(cols, sensor="inclined")


def test_a_time_series_from_columns_equals_the_file(cli):
    rec = magsonde.read_recording(RATES[2])
    cols = rec.to_columns()
    assert cols["output"].dtype == np.float64
    from_cols = magsonde.calibrate(cols, sensor="inclined", name=RATES[2])
    from_file = magsonde.calibrate(RATES[2], sensor="inclined")
    assert from_cols.calibration == from_file.calibration
    assert from_cols.reductions == from_file.reductions


def test_record_ids_may_be_names():
    rec = magsonde.read_recording(RATES[1])
    cols = rec.to_columns()
    cols["record"] = np.array([f"run-{int(r)}" for r in cols["record"]])
    cal = magsonde.calibrate(cols, sensor="inclined")
    ref = magsonde.calibrate(RATES[1], sensor="inclined")
    assert cal.calibration == ref.calibration


def test_a_record_in_two_blocks_is_refused():
    cols = magsonde.read_recording(RATES[1]).to_columns()
    rec = cols["record"].copy()
    rec[-1] = 0
    cols["record"] = rec
    with pytest.raises(magsonde.InputError, match="continues after another record started"):
        magsonde.calibrate(cols, sensor="inclined")


def test_multi_rate_recording_equals_the_cli(cli):
    cal = magsonde.calibrate(RATES, sensor="inclined")
    assert cal.frequency["verdict"]["explanation"] == "rolloff"
    assert [r["spin_hz"] for r in cal.rates] == [2.0, 5.0, 10.0, 20.0]
    assert cal.to_json() == cli("calibrate", *RATES, "--sensor", "inclined", "--json").stdout
    assert "rolloff" in cal._repr_html_()
    # The frequency analysis' keys are attributes too.
    assert cal.verdict == cal.frequency["verdict"]
    assert cal.models == cal.frequency["models"] and cal.next_rate is None


def test_read_recording_then_calibrate():
    rec = magsonde.read_recording(RATES)
    assert len(rec) == 48
    r = rec.records[0]
    assert r.spin_hz == 2.0 and r.t_s.dtype == np.float64 and len(r.output) == len(r)
    assert r.roll_rad is not None
    assert r.ideal is None  # a lab file has no simulated stages
    cal = magsonde.calibrate(rec, sensor="inclined")
    ref = magsonde.calibrate(RATES, sensor="inclined")
    assert cal.rates == ref.rates
    assert cal.frequency == ref.frequency


def test_run_sheet_equals_the_cli(cli):
    cal = magsonde.calibrate(manifest=LAB, columns="output=adc,t_s=t_ms", sensor="inclined")
    out = cli("calibrate", "--manifest", LAB, "--columns", "output=adc,t_s=t_ms",
              "--sensor", "inclined", "--json").stdout
    assert cal.to_json() == out
    one = magsonde.calibrate(manifest=LAB, columns="output=adc,t_s=t_ms", sensor="inclined",
                             threads=1)
    assert one.to_json() == out
    rec = magsonde.read_recording(manifest=LAB, columns="output=adc,t_s=t_ms")
    with open(LAB) as f:
        assert len(rec) == sum(1 for _ in f) - 1
    assert magsonde.calibrate(rec, sensor="inclined").frequency == cal.frequency


@pytest.mark.parametrize(
    "kwargs, cli_args, spellings",
    [
        (dict(mount_deg=90.0), ["--mount-deg", "90"],
         [("mount_deg=90", "--mount-deg 90"), ("sensor=orthogonal", "--sensor orthogonal")]),
        (dict(field=-1.0), ["--field=-1"], [("field=-1", "--field -1")]),
        (dict(conf_level=1.5), ["--conf-level", "1.5"], [("conf_level=1.5", "--conf-level 1.5")]),
        (dict(reduce="bogus"), None, None),
        (dict(latency="soon"), None, None),
    ],
)
def test_bad_options_raise_the_cli_message_with_keywords(cli, kwargs, cli_args, spellings):
    with pytest.raises(magsonde.InputError) as e:
        magsonde.calibrate(TABLE2, sensor="inclined", **kwargs)
    assert isinstance(e.value, ValueError)
    if cli_args is not None:
        p = cli("calibrate", TABLE2, "--sensor", "inclined", *cli_args, check=False)
        assert p.returncode == 2
        # The same message, each option named as the keyword argument given.
        message = str(e.value)
        for keyword, flag in spellings:
            assert keyword in message, message
            message = message.replace(keyword, flag)
        assert "--" not in str(e.value)
        assert p.stderr.strip() == f"error: {message}"


@pytest.mark.parametrize(
    "kwargs, cli_args, spellings",
    [
        # A record file without `output`: the fix is the columns keyword.
        (dict(), [], [("rename your columns with columns,", "rename your columns with --columns,")]),
        # Times in ms read as seconds: the fix is time_unit=ms.
        (dict(columns="output=adc,t_s=t_ms", time_unit="s"),
         ["--columns", "output=adc,t_s=t_ms", "--time-unit", "s"],
         [("give time_unit=ms", "give --time-unit ms")]),
    ],
)
def test_data_errors_name_the_keyword_that_fixes_them(cli, kwargs, cli_args, spellings):
    with pytest.raises(magsonde.InputError) as e:
        magsonde.calibrate(manifest=LAB, sensor="inclined", **kwargs)
    p = cli("calibrate", "--manifest", LAB, "--sensor", "inclined", *cli_args, check=False)
    assert p.returncode == 2
    message = str(e.value)
    assert "--" not in message, message
    for keyword, flag in spellings:
        assert keyword in message, message
        message = message.replace(keyword, flag)
    assert p.stderr.strip() == f"error: {message}"


def test_missing_file_message_equals_the_cli(cli):
    with pytest.raises(magsonde.InputError) as e:
        magsonde.calibrate("no/such.csv", sensor="inclined")
    p = cli("calibrate", "no/such.csv", "--sensor", "inclined", check=False)
    assert p.stderr.strip() == f"error: {e.value}"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(sensor="diagonal"), "sensor=diagonal"),
        (dict(sensor="inclined", reduce="mean,mean"), "reduce=mean,mean"),
        (dict(sensor="inclined", delimiter="|"), "delimiter=|"),
        (dict(sensor="inclined", columns="nonsense"), "columns=nonsense"),
        (dict(sensor="inclined", time_unit="h"), "time_unit=h"),
        (dict(sensor="inclined", angle_unit="grad"), "angle_unit=grad"),
        (dict(sensor="inclined", outliers="sometimes"), "outliers=sometimes"),
        (dict(sensor="inclined", plots=True, format="gif"), "format=gif"),
        (dict(sensor="inclined", manifest=LAB), "not both"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(magsonde.InputError, match=re.escape(message)):
        magsonde.calibrate(TABLE2, **kwargs)


def test_data_of_another_type_is_refused():
    with pytest.raises(magsonde.InputError, match="data of type int"):
        magsonde.calibrate(3, sensor="inclined")
    with pytest.raises(magsonde.InputError, match="expected data"):
        magsonde.calibrate(sensor="inclined")
    with pytest.raises(magsonde.InputError, match="a reduced table, not a recording"):
        magsonde.read_recording(TABLE2)


def test_figures_and_report_html():
    cal = magsonde.calibrate(TABLE2, sensor="inclined", plots=True)
    assert cal.figures, "plots=True draws the figures"
    fig = cal.figures[0]
    assert fig.format == "png" and fig.data[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig._repr_png_() == fig.data and fig._repr_svg_() is None
    assert cal.report_html.lstrip().lower().startswith("<!doctype html")
    svg = magsonde.calibrate(TABLE2, sensor="inclined", plots=True, format="svg")
    assert svg.figures[0]._repr_svg_().lstrip().startswith("<")
    assert "<table" in cal._repr_html_()


def test_figure_save(tmp_path):
    fig = magsonde.calibrate(TABLE2, sensor="inclined", plots=True).figures[0]
    out = tmp_path / fig.name
    fig.save(out)
    assert out.read_bytes() == fig.data


def test_warnings_are_python_warnings():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        magsonde.calibrate(RATES[2], sensor="inclined")
    assert any(issubclass(x.category, magsonde.MagsondeWarning) for x in w)
    assert issubclass(magsonde.MagsondeWarning, UserWarning)


def test_warnings_name_keywords_and_the_document_names_flags(cli):
    clipped = "tests/bad_inputs/rec_clipped.csv"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        cal = magsonde.calibrate(clipped, sensor="inclined")
    texts = [str(x.message) for x in w if issubclass(x.category, magsonde.MagsondeWarning)]
    assert any("give keep_clipped=True to use them as they are" in t for t in texts), texts
    assert not any("--" in t for t in texts), texts
    # The document is the CLI's, byte for byte: its sentences name the flags.
    assert cal.to_json() == cli("calibrate", clipped, "--sensor", "inclined", "--json").stdout
    assert "give --keep-clipped to use them" in cal.to_json()


def test_attribute_errors_name_the_keys():
    cal = magsonde.calibrate(TABLE2, sensor="inclined")
    with pytest.raises(AttributeError, match="calibration"):
        cal.no_such_key


def test_an_uncertainty_budget_equals_the_cli(cli):
    args = [TABLE2, "--sensor", "inclined", "--outliers-average", "manual:3,4",
            "--budget", "scenarios/budget/example.toml"]
    cal = magsonde.calibrate(TABLE2, sensor="inclined", outliers_average="manual:3,4",
                             budget="scenarios/budget/example.toml")
    assert cal.to_json() == cli("calibrate", *args, "--json").stdout
    assert cal.text == cli("calibrate", *args).stdout
    assert "Uncertainty budget (scenarios/budget/example.toml)" in cal.text
