"""The run's timeseries stored by column while the loop goes (sims.timeseries), and the logger streaming into it."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_lipm.robot.description import load_robot
from sims.diagram import build_simulation
from sims.metrics import PHASE_NAMES, TIMESERIES_COLUMNS
from sims.outputs import PLOT_MAX_SAMPLES, plot_columns, write_csv
from sims.run import _make_controller, _make_logger
from sims.settings import RunConfig
from sims.timeseries import SCRATCH_PREFIX, CsvColumns, TimeseriesStore

COLUMNS = ["t_s", "x_m", "n", "phase", "maybe"]


def _rows(n, start=0):
    rng = np.random.default_rng(start)
    return [
        [0.001 * (start + i), float(rng.normal()), int(i % 3), PHASE_NAMES[i % 3], "" if i % 2 else 1e-12 * i]
        for i in range(n)
    ]


def test_store_writes_the_csv_of_write_csv_and_gives_back_every_column(tmp_path):
    batches = [_rows(5), _rows(1, 5), _rows(17, 6)]
    rows = [r for b in batches for r in b]
    store = TimeseriesStore(tmp_path / "timeseries.csv", COLUMNS, {"phase": PHASE_NAMES})
    for batch in batches:
        store.append(batch)
    store.append([])
    store.close()
    write_csv(tmp_path / "oracle.csv", COLUMNS, rows)
    assert (tmp_path / "timeseries.csv").read_bytes() == (tmp_path / "oracle.csv").read_bytes()
    assert len(store) == len(rows)
    np.testing.assert_array_equal(store.column("x_m"), [r[1] for r in rows])  # full precision, not the CSV's
    np.testing.assert_array_equal(store.column("n"), [r[2] for r in rows])
    assert list(store.text_column("phase")) == [r[3] for r in rows]
    maybe = store.column("maybe")
    assert all(math.isnan(m) if r[4] == "" else m == r[4] for m, r in zip(maybe, rows))
    csv_columns = CsvColumns(tmp_path / "timeseries.csv")  # the same columns read back from the CSV
    np.testing.assert_allclose(csv_columns.column("x_m"), store.column("x_m"), rtol=1e-8)
    assert list(csv_columns.text_column("phase")) == [r[3] for r in rows]
    assert np.isnan(csv_columns.column("maybe")[1]) and np.isnan(csv_columns.column("absent")).all()
    store.discard()
    assert not any(p.name.startswith(SCRATCH_PREFIX) for p in tmp_path.iterdir())
    assert (tmp_path / "timeseries.csv").exists()


@pytest.mark.parametrize(
    "rows",
    [
        [[math.nan, 1.0, 2, PHASE_NAMES[0], ""], [0.1, math.inf, -3, PHASE_NAMES[1], -math.inf]],  # NaN first, inf
        [[1e-300, -0.0, 0, PHASE_NAMES[2], np.float64(2.5)], [0.2, None, np.int64(7), PHASE_NAMES[0], None]],
        [[0.0, math.nan, 1, PHASE_NAMES[1], math.nan]],  # neighbouring empty cells at a line's end
        [[0.0, 1.0, 12345678901, PHASE_NAMES[0], ""]],  # an int %.9g would round: the csv writer's path
        [[0.0, 1.0, True, PHASE_NAMES[0], ""]],  # a bool: the csv writer's path
        [[0.0, np.float32(1.1), 1, PHASE_NAMES[0], "3.50"]],  # a float32's str, a text cell: as they are
    ],
)
def test_store_writes_every_kind_of_cell_as_write_csv_does(tmp_path, rows):
    store = TimeseriesStore(tmp_path / "timeseries.csv", COLUMNS, {"phase": PHASE_NAMES})
    store.append(rows)
    store.close()
    write_csv(tmp_path / "oracle.csv", COLUMNS, rows)
    assert (tmp_path / "timeseries.csv").read_bytes() == (tmp_path / "oracle.csv").read_bytes()
    store.discard()


def test_the_logger_streams_its_rows_in_batches_and_keeps_none_of_them(tmp_path):
    robot = load_robot("kajita_humanoid")
    config = RunConfig()
    config.controller.kind = "pd"
    sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
    store = TimeseriesStore(tmp_path / "timeseries.csv", TIMESERIES_COLUMNS, {"phase": PHASE_NAMES})
    batches = []

    class Tee:
        def append(self, rows):
            batches.append(rows)
            store.append(rows)

    sim.logger.set_sink(Tee())
    simulator = Simulator(sim.diagram)
    sim.plant.SetPositions(sim.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), sim.model, sim.q0)
    for k in range(1, 25):
        simulator.AdvanceTo(0.05 * k)
        sim.logger.flush(200)  # as the run loop does, with a smaller batch
    sim.logger.flush()
    store.close()
    assert sim.logger.rows == []  # nothing kept in memory
    # each batch but the last waited for the threshold, and holds at most one chunk of ticks more
    assert len(batches) >= 5 and all(200 <= len(b) <= 250 for b in batches[:-1]) and len(batches[-1]) <= 250
    rows = [r for b in batches for r in b]
    assert len(store) == len(rows) == pytest.approx(1201, abs=1)
    t = store.column("t_s")
    np.testing.assert_allclose(np.diff(t), 1e-3, atol=1e-9)  # every tick, in order, across the batches
    for name in ("com_z_m", "lf_fn_N", "rf_friction_ratio"):
        np.testing.assert_array_equal(store.column(name), [r[TIMESERIES_COLUMNS.index(name)] for r in rows])
    # what happened: standing on both feet, within the friction cone, the weight on the soles
    assert np.all(store.column("lf_contact")[10:] == 1) and np.all(store.column("rf_contact")[10:] == 1)
    assert max(np.max(store.column("lf_friction_ratio")), np.max(store.column("rf_friction_ratio"))) <= 1.0
    weight = 9.81 * 56.0
    assert store.column("lf_fn_N")[-1] + store.column("rf_fn_N")[-1] == pytest.approx(weight, rel=0.02)
    assert set(store.text_column("phase")) == {"ds"}
    store.discard()


def test_plots_thin_a_long_run_to_at_most_plot_max_samples_and_keep_its_ends_in_reach():
    class Series:
        def __init__(self, n):
            self.n = n

        def __len__(self):
            return self.n

        def column(self, name):
            return np.arange(self.n, dtype=float)

    short, stride = plot_columns(Series(PLOT_MAX_SAMPLES))
    assert stride == 1 and len(short("t_s")) == PLOT_MAX_SAMPLES  # a run up to the limit is drawn whole
    long_, stride = plot_columns(Series(3 * PLOT_MAX_SAMPLES + 1))
    t = long_("t_s")
    assert stride == 4 and len(t) <= PLOT_MAX_SAMPLES and t[-1] >= 3 * PLOT_MAX_SAMPLES + 1 - stride
