"""Root loci, stability maps, Bramwell's Fig. 5.12 and the ``locus`` / ``map`` commands.

Needs matplotlib (the ``plot`` extra); skipped without it. The longitudinal pipeline is
compiled once (every sweep here has at most 256 points, one chunk size) and shared with
``test_sweep.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import matplotlib.image  # noqa: E402

from jaxheli import cli, plot  # noqa: E402
from jaxheli.sweeps import SweepResult

ROOT = Path(__file__).resolve().parents[1]
PNG = b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------------------- tracking
def _shuffle_rows(lam, seed=0):
    rng = np.random.default_rng(seed)
    return np.stack([row[rng.permutation(len(row))] for row in lam])


def _same_up_to_columns(a, b):
    """Each column of ``a`` equals some column of ``b`` (a permutation)."""
    used = set()
    for j in range(a.shape[1]):
        hit = [
            k for k in range(b.shape[1]) if k not in used and np.allclose(a[:, j], b[:, k], 1e-12)
        ]
        if not hit:
            return False
        used.add(hit[0])
    return True


@pytest.fixture(params=["modes", "fallback"])
def tracker(request, monkeypatch):
    """track_roots through jaxheli.modes.track_modes (when present) and through its own
    fallback matcher."""
    if request.param == "fallback":
        monkeypatch.setattr(plot, "_modes_tracker", lambda: None)
    elif plot._modes_tracker() is None:
        pytest.skip("jaxheli.modes is not there")
    return request.param


def test_track_roots_recovers_shuffled_branches(tracker):
    t = np.linspace(0.0, 1.0, 40)
    lam = np.stack(
        [-1 + 1j * (1 + t), -1 - 1j * (1 + t), -2.5 + t, -0.3 - 0.2 * t + 0.05j * 0], axis=1
    )
    tracked = plot.track_roots(_shuffle_rows(lam))
    assert _same_up_to_columns(tracked, lam)
    assert not _same_up_to_columns(_shuffle_rows(lam), lam)  # the check can fail


def test_track_roots_keeps_straight_through_a_crossing(tracker):
    """Two real roots crossing: the linear prediction keeps each on its straight line."""
    t = np.linspace(0.0, 1.0, 21)
    lam = np.stack([-2.0 + 2 * t, -0.5 - t, -5.0 + 0 * t], axis=1).astype(complex)
    tracked = plot.track_roots(_shuffle_rows(lam, 1))
    assert _same_up_to_columns(tracked, lam)


def test_track_roots_skips_invalid_rows_and_matches_greedily_when_large(tracker):
    t = np.linspace(0.0, 1.0, 15)
    lam = np.stack([k - 3.0 + 0.2 * t for k in range(8)], axis=1).astype(complex)
    shuffled = _shuffle_rows(lam, 2)
    shuffled[5] = np.nan
    tracked = plot.track_roots(shuffled)  # n = 8 > 6: greedy in the fallback
    assert np.all(np.isnan(tracked[5]))
    keep = np.ones(15, bool)
    keep[5] = False
    assert _same_up_to_columns(tracked[keep], lam[keep])


def test_stability_metrics():
    lam = np.array([[-1 + 2j, -1 - 2j, -0.5, 0.0], [0.1 + 1j, 0.1 - 1j, -3.0, -1.0]])
    np.testing.assert_allclose(plot.stability_metric(lam, "abscissa"), [0.0, 0.1])
    np.testing.assert_allclose(
        plot.stability_metric(lam, "damping"), [0.0, -0.1 / abs(0.1 + 1j)], rtol=1e-14
    )
    with pytest.raises(ValueError, match="unknown stability metric"):
        plot.stability_metric(lam, "margin")


def test_stability_map_draws_the_zero_contour():
    x, y = np.linspace(-1, 1, 11), np.linspace(0, 2, 9)
    z = x[:, None] + 0.0 * y[None, :] - 0.2  # boundary at x = 0.2
    fig = plot.new_figure()
    ax = fig.add_subplot(1, 1, 1)
    boundary = plot.stability_map(ax, x, y, z, xlabel="x", ylabel="y")
    assert boundary is not None
    verts = np.concatenate([p.vertices for p in boundary.get_paths()])
    np.testing.assert_allclose(verts[:, 0], 0.2, atol=1e-12)
    fig2 = plot.new_figure()
    assert plot.stability_map(fig2.add_subplot(1, 1, 1), x, y, z - 5.0) is None  # all stable


# ------------------------------------------------------------------------------- Fig. 5.12
@pytest.fixture(scope="module")
def fig512(tmp_path_factory):
    path = tmp_path_factory.mktemp("fig") / "fig5_12.png"
    return plot.fig5_12(path)


def test_fig5_12_is_written(fig512):
    path = fig512["path"]
    assert path.read_bytes()[:8] == PNG
    img = matplotlib.image.imread(path)
    h, w, channels = img.shape
    assert channels in (3, 4) and w > 1200 and 0.35 < h / w < 0.6  # two panels side by side
    assert fig512["n_invalid"] == 0
    assert fig512["with_tailplane"].shape == fig512["without_tailplane"].shape == (51, 4)
    assert fig512["mu"][0] == pytest.approx(0.1) and fig512["mu"][-1] == pytest.approx(0.35)


def test_fig5_12_trend_tailplane_moves_least_stable_root_towards_stability(fig512):
    """Bramwell Fig. 5.12: without the tailplane the least stable root lies further right over
    mu 0.2-0.35, and moves right with speed into instability."""
    mu = fig512["mu"]
    sel = (mu >= 0.2 - 1e-9) & (mu <= 0.35 + 1e-9)
    with_t = np.max(fig512["with_tailplane"].real, axis=1)[sel]
    without = np.max(fig512["without_tailplane"].real, axis=1)[sel]
    assert np.all(without > with_t + 0.1)
    assert np.all(np.diff(without) > 0) and without[-1] > 0.5


def test_library_writes_only_where_told(monkeypatch, tmp_path):
    import inspect

    assert inspect.signature(plot.fig5_12).parameters["path"].default is None
    # the command's default output is the current folder, never the installed package's
    seen = {}
    monkeypatch.setattr(plot, "fig5_12", lambda path: seen.setdefault("path", path)
                        and {"path": path, "n_invalid": 0})  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert plot.main([]) == 0
    assert Path(seen["path"]) == Path("fig5_12.png")
    assert not Path(seen["path"]).is_absolute()


def test_shipped_fig5_12():
    path = ROOT / "docs" / "fig5_12.png"
    assert path.exists(), "regenerate with: python -m jaxheli.plot docs/fig5_12.png"
    assert path.read_bytes()[:8] == PNG


# ------------------------------------------------------------------------------- CLI
def run(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_locus_writes_png_and_data(capsys, tmp_path):
    png, npz = tmp_path / "locus.png", tmp_path / "locus.npz"
    rc, out, err = run(
        capsys, "locus", "generic_hingeless", "--speed", "20:120:10", "-o", str(png),
        "--data", str(npz),
    )  # fmt: skip
    assert rc == 0, err
    assert png.read_bytes()[:8] == PNG and f"wrote {png}" in out
    res = SweepResult.from_npz(npz)
    assert res.axes == ("speed",) and res.shape == (11,) and res.n_invalid == 0
    np.testing.assert_allclose(res.coords["speed"], np.arange(20, 121, 10) * 1852 / 3600)
    # the modes named at the end of the sweep (where jaxheli.modes is there)
    tracked = plot.track_roots(res["roots"])
    names = plot.mode_labels(tracked[-1], res["A"][-1], ("u", "w", "q", "theta"), 120 * 0.5144)
    if plot._modes_tracker() is not None:
        assert names is not None and "phugoid" in names


def test_locus_svg_nondimensional_without_tailplane(capsys, tmp_path):
    svg = tmp_path / "locus.svg"
    rc, out, err = run(
        capsys, "locus", "generic_hingeless", "--speed", "40:140:10", "--nondim",
        "--label", "mu", "--set", "tailplane.volume_ratio=0", "--kind", "locus",
        "-o", str(svg),
    )  # fmt: skip
    assert rc == 0, err
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text


def test_locus_over_a_parameter(capsys, tmp_path):
    png, csv = tmp_path / "lb.png", tmp_path / "lb.csv"
    rc, out, err = run(
        capsys, "locus", "generic_hingeless", "--speed", "100",
        "--param", "rotor.lambda_beta=1.0:1.2:0.05", "-o", str(png), "--data", str(csv),
    )  # fmt: skip
    assert rc == 0, err
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["rotor.lambda_beta", "speed"]
    assert len(csv.read_text().splitlines()) == 1 + 5


def test_map_writes_the_stability_map(capsys, tmp_path):
    png = tmp_path / "map.png"
    rc, out, err = run(
        capsys, "map", "generic_hingeless", "--speed", "100",
        "--x", "rotor.lambda_beta=1.0:1.2:0.05", "--y", "tailplane.volume_ratio=0:0.2:0.05",
        "-o", str(png),
    )  # fmt: skip
    assert rc == 0, err
    assert png.read_bytes()[:8] == PNG
    assert "boundary drawn" in out and "unstable" in out


def test_locus_with_unconverged_trims_writes_the_figure_and_exits_1(capsys, tmp_path):
    """generic_hingeless does not trim from about 195 kt at sea level: those points are left
    out of the figure, reported on stderr, and the exit status is 1."""
    png = tmp_path / "fast.png"
    rc, out, err = run(
        capsys, "locus", "generic_hingeless", "--speed", "150:230:20", "-o", str(png)
    )
    assert rc == 1
    assert png.read_bytes()[:8] == PNG
    assert "NOT CONVERGED" in err and "of 5 points" in err


H = "generic_hingeless"
BAD = [
    ("locus nope -o X.png", "unknown preset"),
    (f"locus {H} -o X.jpg", "unknown format"),
    (f"locus {H} --speed 0:400:10 -o X.png", "--speed 300 kt"),
    (f"locus {H} --density 5 -o X.png", "--density"),
    (f"locus {H} --set rotor.nope=1 -o X.png", "rotor.nope"),
    (f"locus {H} --set rotor.radius -o X.png", "PATH=VALUES"),
    (f"locus {H} --speed 10,20 --param rotor.lambda_beta=1,1.1 -o X.png", "one --speed"),
    (f"locus {H} --speed 80 --param rotor.hub_stiffness=-5,1 -o X.png", "out of range"),
    (f"locus {H} --labels 1 -o X.png", "--labels"),
    (f"map {H} -o X.png", "required"),
    (f"map {H} --x rotor.lambda_beta=1:1.1:0.05 --y rotor.lambda_beta=1,2 -o X.png", "two diff"),
    (f"map {H} --x rotor.lambda_beta=1.1 --y mass.mass=1000,2000 -o X.png", "at least two"),
    (f"map {H} --speed 0:20:10 --x rotor.lambda_beta=1,1.1 --y mass.mass=1,2 -o X.png", "one sp"),
    (f"map {H} --x rotor.lambda_beta=1:2:1e-4 --y mass.mass=1e3:2e3:0.1 -o X.png", "at most"),
]


@pytest.mark.parametrize("line, match", BAD, ids=[m for _, m in BAD])
def test_bad_input_gives_one_error_line_and_exit_2(capsys, tmp_path, line, match):
    argv = [a.replace("X.", str(tmp_path / "X.")) for a in line.split()]
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("jaxheli: error: "), err
    assert match in lines[0]
    assert out == "" and not list(tmp_path.iterdir())


def test_commands_are_wired_into_jaxheli_cli(capsys, tmp_path):
    rc = cli.main(["locus", "nope", "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("jaxheli: error: unknown preset")
