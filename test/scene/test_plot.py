"""
Pictures: files written at the requested size, not blank, showing the motion where it is.

The pixel checks draw the same motion at scale 0 and at its visible scale and
compare the two images: they must differ, and only around the part that moves.
"""

import os
import subprocess
import sys

from discus_ros import plotting
from discus_ros.cli import main
from discus_ros.core.model import model_from_dict
from discus_ros.core.modes import solve_modes
from discus_ros.scene import Scene
import matplotlib.image
import numpy as np
import pytest
from scene_harness import example_data


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    """Write the example station with drawing geometry to a YAML file."""
    import yaml
    path = tmp_path_factory.mktemp('model') / 'station.yaml'
    path.write_text(yaml.safe_dump(example_data()))
    return str(path)


def read_png(path):
    """Return the RGB array of a PNG file (rows, columns, 3) in 0..1."""
    return matplotlib.image.imread(path)[..., :3]


def assert_not_blank(img):
    """Check that a picture has ink: a fair share of non-white pixels and several colours."""
    ink = np.any(img < 0.95, axis=2)
    assert ink.mean() > 0.02
    assert len(np.unique((img * 255).astype(int).reshape(-1, 3), axis=0)) > 20


def render(fig):
    """Return the RGB pixels of a figure as drawn by its Agg canvas."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


# --------------------------------------------------------------------------- files

def test_mode_png_has_the_requested_size(model_file, tmp_path, capsys):
    out = tmp_path / 'mode.png'
    assert main(['plot', model_file, '--mode', '3', '-o', str(out), '--size', '640x480']) == 0
    assert capsys.readouterr().out.strip() == f'wrote {out}'
    img = read_png(out)
    assert img.shape == (480, 640, 3)
    assert_not_blank(img)


def test_default_size_and_name(model_file, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(['plot', model_file, '--mode', '2', '--scale', '50']) == 0
    assert read_png(tmp_path / 'mode_02.png').shape == (900, 1200, 3)


def test_svg_is_written(model_file, tmp_path):
    out = tmp_path / 'mode.svg'
    assert main(['plot', model_file, '--mode', '1', '-o', str(out), '--size', '500x400']) == 0
    text = out.read_text()
    assert '<svg' in text and 'width="360pt"' in text and 'height="288pt"' in text


def test_spectrum_and_energy_pictures(model_file, tmp_path):
    for option, size in (('--spectrum', (700, 500)), ('--energy', (900, 600))):
        out = tmp_path / f'{option[2:]}.png'
        assert main(['plot', model_file, option, '-o', str(out),
                     '--size', f'{size[0]}x{size[1]}']) == 0
        img = read_png(out)
        assert img.shape == (size[1], size[0], 3)
        assert_not_blank(img)
    out = tmp_path / 'groups.png'
    assert main(['plot', EXAMPLE, '--energy', '--by', 'group', '-o', str(out)]) == 0
    assert_not_blank(read_png(out))


def test_all_writes_one_file_per_mode(model_file, tmp_path):
    assert main(['plot', model_file, '--all', str(tmp_path), '-n', '3', '--size', '400x300'])\
        == 0
    names = sorted(os.listdir(tmp_path))
    assert names == ['mode_01.png', 'mode_02.png', 'mode_03.png']
    for name in names:
        img = read_png(tmp_path / name)
        assert img.shape == (300, 400, 3)
        assert_not_blank(img)


# --------------------------------------------------------------------------- pixels

def test_only_the_moving_wing_changes_the_picture():
    station = model_from_dict(example_data(), 'station.yaml')
    scene = Scene(station)
    system = scene.system
    q = np.zeros(system.dof)
    q[system.components[system.component_names.index('WingA')].dofs.start] = 1.0  # bending
    scale = scene.auto_scale(q)
    assert scale > 0
    size = (900, 700)
    still = plotting.deformation_figure(scene, q, scale=0.0, title='t', size=size)
    moved = plotting.deformation_figure(scene, q, scale=scale, title='t', size=size)
    a, b = render(still), render(moved)
    assert a.shape == b.shape == (700, 900, 3)
    wing = [k for k, body in enumerate(scene.bodies) if body.component == 'WingA'][0]
    wing_pts = np.vstack([scene.bodies[wing].points, scene.deformed(q, scale)[wing].points])
    changed_views = 0
    for (ax_a, hv), (ax_b, hv_b) in zip(still.discus_views, moved.discus_views):
        assert hv == hv_b
        assert np.allclose(ax_a.get_xlim(), ax_b.get_xlim())
        x0, y0, x1, y1 = np.round(ax_b.get_window_extent().extents).astype(int)
        rows = slice(size[1] - y1 + 2, size[1] - y0 - 2)
        cols = slice(x0 + 2, x1 - 2)
        diff = np.any(a[rows, cols] != b[rows, cols], axis=2)
        r, c = np.nonzero(diff)
        px = ax_b.transData.transform(wing_pts[:, list(hv)])
        pad = 10
        cmin, cmax = px[:, 0].min() - x0 - 2 - pad, px[:, 0].max() - x0 - 2 + pad
        rmin = (size[1] - px[:, 1].max()) - (size[1] - y1 + 2) - pad
        rmax = (size[1] - px[:, 1].min()) - (size[1] - y1 + 2) + pad
        # Every changed pixel is near the wing (undeformed or deformed).
        assert np.all((c >= cmin) & (c <= cmax) & (r >= rmin) & (r <= rmax)), hv
        if len(r) > 50:
            changed_views += 1
    # The wing bends along z: visible in the two views that show z.
    assert changed_views >= 2


def test_mode_figure_differs_from_the_undeformed():
    station = model_from_dict(example_data(), 'station.yaml')
    result = solve_modes(station, count=9)
    size = (800, 600)
    for mode in (1, 9):
        still = render(plotting.mode_figure(result, mode, scale=1e-12, size=size))
        moved_fig = plotting.mode_figure(result, mode, size=size)
        moved = render(moved_fig)
        ax, _ = moved_fig.discus_views[0]
        x0, y0, x1, y1 = np.round(ax.get_window_extent().extents).astype(int)
        view = (slice(size[1] - y1, size[1] - y0), slice(x0, x1))
        assert np.any(still[view] != moved[view], axis=2).mean() > 0.002
    notes = ' '.join(t.get_text() for t in moved_fig.texts)
    assert 'mode 9' in moved_fig.get_suptitle()
    assert f'{result.frequencies_hz[8]:.3f} Hz' in moved_fig.get_suptitle()
    assert result.descriptions()[8].description in moved_fig.get_suptitle()
    assert 'deformed x' in notes


# --------------------------------------------------------------------------- bad input

BAD = [
    (['--mode', '99'], r'--mode 99: out of range, .* has 18 elastic modes'),
    (['--mode', '0'], r'numbered from 1'),
    (['--mode', 'two'], r'--mode: expected a whole number'),
    (['--mode', '1', '--size', '640'], r'--size: expected WIDTHxHEIGHT'),
    (['--mode', '1', '--size', '20x20'], r'out of range \(100 to 10000 pixels\)'),
    (['--mode', '1', '--scale', '0'], r'--scale: must be a finite number > 0'),
    (['--mode', '1', '--scale', 'nan'], r'--scale: must be a finite number > 0'),
    (['--mode', '1', '-o', 'mode.jpg'], r"unsupported picture format '.jpg'"),
    (['--mode', '1', '-o', '/nonexistent/dir/m.png'], r'does not exist'),
    (['--spectrum', '--energy'], r'exactly one of'),
    ([], r'exactly one of'),
    (['--all', '/nonexistent/dir'], r'not a directory'),
]


@pytest.mark.parametrize('args, message', BAD, ids=[' '.join(a) or 'none' for a, _ in BAD])
def test_bad_arguments_give_one_line_and_status_2(args, message, capsys, tmp_path,
                                                  monkeypatch):
    import re
    monkeypatch.chdir(tmp_path)
    assert main(['plot', EXAMPLE] + args) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('discus: error: ')
    assert re.search(message, err), err
    assert os.listdir(tmp_path) == []


def test_headless_subprocess_and_bad_model(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ('DISPLAY', 'MPLBACKEND')}
    bad = tmp_path / 'bad.yaml'
    data = example_data()
    data['modules'][0]['geometry'] = {'type': 'box', 'size': [1.0, 0.0, 1.0]}
    import yaml
    bad.write_text(yaml.safe_dump(data))
    cmd = [sys.executable, '-m', 'discus_ros.cli', 'plot']
    proc = subprocess.run(cmd + [str(bad), '--mode', '1'], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"discus: error: {bad}: module 'Core', field "
                                   "'geometry.size[1]': must be > 0, got 0")
    out = tmp_path / 'm.png'
    proc = subprocess.run(cmd + [EXAMPLE, '--mode', '1', '-o', str(out)], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert read_png(out).shape == (900, 1200, 3)
