"""
What a picture can show: modes the drawn geometry misses, said in the picture and on stderr.

The example station's WingA is drawn as a line through one node and WingB (no nodes) as a
line carried by its mount: their twisting mode (5) moves no drawn point (8e-15 m), their
bending modes are drawn on WingA only. The reference is the energy split of the core
(``ModalResult.descriptions``: the wings' share of the kinetic energy) and the fix the
message gives, applied: with a panel and a node the same modes are drawn moving.
"""

import copy

from conftest import EXAMPLE_MODEL
from discus_ros.cli import main as cli_main
import numpy as np
import pytest
import yaml


@pytest.fixture(scope='module')
def example():
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.scene import Scene
    result = solve_modes(load_model(EXAMPLE_MODEL))
    return result, Scene(result.system)


def _share(result, mode, names):
    d = result.descriptions()[mode - 1]
    return sum(d.kinetic_energy[n] for n in names)


def test_twisting_wings_cannot_be_shown_and_the_message_says_why(example):
    from discus_ros.scene import mode_vector, visibility
    result, scene = example
    d = result.descriptions()[4]
    assert d.description == 'Solar Wing Twisting'
    seen = visibility(scene, mode_vector(result, 5))
    assert not seen.shown
    assert seen.drawn_peak_m < 1e-12              # a stick cannot show a twist
    # The hidden share is the wings' kinetic energy (the core's energy split).
    assert seen.hidden_share == pytest.approx(_share(result, 5, ['WingA', 'WingB']),
                                              abs=1e-9)
    assert {p.component for p in seen.parts} == {'WingA', 'WingB'}
    text = seen.summary()
    assert text.startswith('the drawing cannot show this motion: 100 %')
    assert 'WingB: no nodes' in text and 'beam idealisation' in text
    assert 'recovery matrices' in text
    assert 'WingA: a line through its nodes cannot show a twist' in text and 'panel' in text
    # The verdict is independent of the scale of the shape (the lengths scale with it).
    scaled = visibility(scene, 7.0 * mode_vector(result, 5))
    assert scaled.hidden_share == pytest.approx(seen.hidden_share, rel=1e-12)
    assert [p.component for p in scaled.parts] == [p.component for p in seen.parts]
    assert scaled.parts[0].motion_m == pytest.approx(7.0 * seen.parts[0].motion_m, rel=1e-12)


def test_partly_drawn_and_fully_drawn_modes(example):
    from discus_ros.scene import mode_vector, visibility
    result, scene = example
    # Mode 1: both wings bend; WingB (no nodes) is not drawn: about half, said as partial.
    seen = visibility(scene, mode_vector(result, 1))
    assert seen.shown and seen.partial
    assert [p.component for p in seen.parts] == ['WingB']
    assert seen.hidden_share == pytest.approx(_share(result, 1, ['WingB']), abs=1e-9)
    assert seen.summary().startswith('the drawing shows only part of this motion')
    # The rigid-module modes are drawn: nothing to say.
    for mode in (7, 9, 11):
        seen = visibility(scene, mode_vector(result, mode))
        assert seen.shown and not seen.partial and seen.summary() == '', mode


def test_the_advised_fix_shows_the_twist(tmp_path):
    """Give the wings a panel and WingB a node (the message's advice): mode 5 is drawn."""
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.scene import mode_vector, Scene, visibility
    with open(EXAMPLE_MODEL) as fh:
        doc = yaml.safe_load(fh)
    panel = {'type': 'panel', 'outline': [[0.0, -1.0, 0.0], [10.0, -1.0, 0.0],
                                          [10.0, 1.0, 0.0], [0.0, 1.0, 0.0]]}
    fixed = copy.deepcopy(doc)
    wing_a, wing_b = fixed['appendages']
    wing_a['geometry'] = dict(panel)
    wing_b['geometry'] = dict(panel)
    wing_b['nodes'] = copy.deepcopy(wing_a['nodes'])
    path = tmp_path / 'fixed.yaml'
    path.write_text(yaml.safe_dump(fixed))
    result = solve_modes(load_model(path))
    scene = Scene(result.system)
    for mode in range(1, result.count + 1):
        seen = visibility(scene, mode_vector(result, mode))
        if result.descriptions()[mode - 1].dominant == 'Solar Wing':
            assert seen.shown and not seen.partial, (mode, seen.summary())
    twist = [m for m in range(1, result.count + 1)
             if result.descriptions()[m - 1].description == 'Solar Wing Twisting']
    # A panel edge 1 m off the axis moves by the node's twist rotation (1.0954 rad per unit
    # amplitude) times 1 m: drawn.
    assert twist and all(visibility(scene, mode_vector(result, m)).drawn_peak_m > 1e-3
                         for m in twist)


def test_plot_says_so_in_the_title_and_on_stderr(tmp_path, capsys, saved_figures):
    figures = saved_figures
    out = tmp_path / 'm5.png'
    assert cli_main(['plot', EXAMPLE_MODEL, '--mode', '5', '-o', str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == f'wrote {out}'
    lines = captured.err.strip().split('\n')
    assert len(lines) == 1
    assert lines[0].startswith('discus: warning: mode 5 (2.2 Hz, Solar Wing Twisting): the '
                               'drawing cannot show this motion')
    fig = figures[-1]
    assert fig._suptitle.get_text().endswith('Solar Wing Twisting (not visible in this '
                                             'drawing)')
    texts = ' '.join(t.get_text() for t in fig.texts).replace('\n', ' ')
    assert 'The drawing cannot show this motion' in texts and 'WingB: no nodes' in texts
    # A rigid-module mode: no warning, a plain title.
    assert cli_main(['plot', EXAMPLE_MODEL, '--mode', '9', '-o', str(tmp_path / 'm9.png')]) == 0
    assert capsys.readouterr().err == ''
    assert 'not visible' not in figures[-1]._suptitle.get_text()
    # --all: one warning line per mode concerned (5, 6, 18 cannot; 1, 3, 4 partly).
    assert cli_main(['plot', EXAMPLE_MODEL, '--all', str(tmp_path)]) == 0
    err = capsys.readouterr().err.strip().split('\n')
    assert [int(line.split()[3]) for line in err] == [1, 3, 4, 5, 6, 18]


def test_bode_db_and_legend_outside_the_panels(tmp_path):
    from discus_ros.commands.bode import bode_figure, frequency_grid, marked_modes
    from discus_ros.core.model import load_model
    from discus_ros.core.plant import plant
    p = plant(load_model(EXAMPLE_MODEL), ['Core:mx', 'Core:fz'],
              ['pose:WingA/tip:z', 'load:WingA:mx'])
    response = p.frequency_response(frequency_grid(p, 0.1, 20.0, 200))
    marked = marked_modes(p, response)
    for db in (False, True):
        fig = bode_figure(p, response, marked, db=db)
        fig.canvas.draw()
        magnitude_axes = fig.axes[0::2]
        for o, ax in enumerate(magnitude_axes):
            for i, line in enumerate(ax.get_lines()[:2]):
                expected = response.magnitude[:, o, i]
                if db:
                    expected = 20.0 * np.log10(expected)
                np.testing.assert_allclose(line.get_ydata(), expected, rtol=1e-12)
            assert ax.get_yscale() == ('linear' if db else 'log')
            assert ('dB' in ax.get_ylabel()) == db
        # The legend lies outside every panel: it covers no curve.
        box = fig.discus_legend.get_window_extent()
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent()), ax.get_ylabel()
        names = [t.get_text() for t in fig.discus_legend.get_texts()]
        assert names == ['Core.mx [N m]', 'Core.fz [N]']
    out = tmp_path / 'db.png'
    assert cli_main(['bode', EXAMPLE_MODEL, '--input', 'Core:fz', '--output', 'load:Lab:fz',
                     '--db', '-o', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_skylab_drawn_with_geometry_shows_every_mode():
    """The packaged model has geometry for every part: no mode is reported hidden."""
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.core.inputs import default_model_path
    from discus_ros.scene import mode_vector, Scene, visibility
    result = solve_modes(load_model(default_model_path()))
    scene = Scene(result.system)
    hidden = [m for m in range(1, result.count + 1)
              if visibility(scene, mode_vector(result, m)).summary()]
    assert hidden == []
