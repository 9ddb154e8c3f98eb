"""
``discus view``: the page opened in a real browser (headless Chromium), its data read back.

The example station with a recorded run (``discus simulate --csv --bag --json``). Checked:

* the screenshot Chromium takes of Skylab's page (the packaged model) is not blank and shows
  the station: pixels of the groups' own colours in the plot, against the same page with the
  station removed (no body), which has none;
* the DOM Chromium dumps after the page's script has run (``data-discus-ready`` set once
  plotly has drawn): its ``discus-data`` frequencies are those of ``discus modes --json`` to 4
  significant digits, and the mode selector lists every mode (number, frequency, description);
* the replay: the fitted coordinates put the recorded frames where the run's CSV (read with
  the csv module) has them, through :meth:`Scene.frame_displacements` (not the maps the fit
  uses), from the CSV, the bag and the JSON document alike;
* bad input: one line, exit status 2, no page written.

Tests wait for the browser's files by polling; no time bound.
"""

import colorsys
import contextlib
import csv
import io
import json
import shutil
import subprocess

from conftest import EXAMPLE_MODEL, wait_for
from discus_ros.cli import main as cli_main
import numpy as np
import pytest

CHROMIUM = shutil.which('chromium')
#: Browser flags of the brief: headless, software WebGL (SwiftShader).
FLAGS = ['--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
         '--window-size=1200,800', '--hide-scrollbars', '--mute-audio']
WRENCH = 'docking_port=300,0,40,0,0,5'


def quiet(argv):
    """Run ``discus ARGV``; return (status, stdout)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli_main(argv)
    return status, out.getvalue()


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """Record a run of the example station and write its page (``discus view --run``)."""
    tmp = tmp_path_factory.mktemp('view')
    paths = {'csv': tmp / 'run.csv', 'bag': tmp / 'run_bag', 'json': tmp / 'run.json',
             'page': tmp / 'station.html', 'tmp': tmp}
    status, out = quiet(['simulate', EXAMPLE_MODEL, '--wrench', WRENCH, '--duration', '1',
                         '--dt', '0.01', '--csv', str(paths['csv']), '--bag',
                         str(paths['bag']), '--json'])
    assert status == 0
    paths['json'].write_text(out)
    status, out = quiet(['view', EXAMPLE_MODEL, '--run', str(paths['csv']), '-o',
                         str(paths['page'])])
    assert status == 0
    assert out.strip().startswith(f'wrote {paths["page"]} (')
    return paths


def browser(page, tmp, *action):
    """Run headless Chromium on ``page`` with ``action`` flags; return its stdout."""
    assert CHROMIUM, 'chromium is not installed (tools/setup.sh installs it: apt-get)'
    profile = tmp / f'profile-{len(list(tmp.glob("profile-*")))}'
    proc = subprocess.run([CHROMIUM, *FLAGS, f'--user-data-dir={profile}', *action,
                           page.as_uri()], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def screenshot(page, tmp, name):
    """Return the RGB pixels (H, W, 3) of Chromium's screenshot of ``page``."""
    from PIL import Image
    shot = tmp / name
    browser(page, tmp, f'--screenshot={shot}')
    assert wait_for(lambda: shot.exists() and shot.stat().st_size > 0)
    with Image.open(shot) as image:
        return np.asarray(image.convert('RGB'), dtype=float) / 255.0


def group_pixels(pixels, color):
    """Return how many pixels have the hue of ``color`` (#rrggbb), saturated (shading aside)."""
    rgb = [int(color[k:k + 2], 16) / 255.0 for k in (1, 3, 5)]
    hue, _, _ = colorsys.rgb_to_hsv(*rgb)
    top, low = pixels.max(axis=2), pixels.min(axis=2)
    sat = np.where(top > 0, (top - low) / np.maximum(top, 1e-9), 0.0)
    hsv = np.array([colorsys.rgb_to_hsv(*p)[0] for p in pixels[sat > 0.35].reshape(-1, 3)])
    if hsv.size == 0:
        return 0
    # Hue distance on the circle; 0.03 of a turn (11 degrees) keeps tab10's colours apart.
    dist = np.abs((hsv - hue + 0.5) % 1.0 - 0.5)
    return int(np.sum(dist < 0.03))


def test_screenshot_shows_the_station(run):
    from discus_ros.view import read_page_data, write_page
    page = run['tmp'] / 'skylab.html'
    status, out = quiet(['view', '-o', str(page)])          # the packaged model: Skylab
    assert status == 0 and out.strip().startswith(f'wrote {page} (')
    doc = read_page_data(str(page))
    empty = dict(doc, bodies=[], points=[])
    for mode in empty['modes']:
        mode['shape'] = {'dtype': 'int16', 'shape': [0, 3], 'factor': 1.0, 'data': ''}
    empty['replay'] = None
    bare = write_page(empty, str(run['tmp'] / 'bare.html'))
    station = screenshot(page, run['tmp'], 'station.png')
    blank = screenshot(type(page)(bare), run['tmp'], 'bare.png')
    assert station.shape == blank.shape == (800, 1200, 3)
    # Not blank: the page has text and a drawing (a blank page has a single colour).
    assert np.std(station) > 0.02
    # The plot: below the bar of controls and the mode's lines of text (200 pixels).
    station, blank = station[200:], blank[200:]
    colors = sorted({b['color'] for b in doc['bodies']})
    drawn = {c: group_pixels(station, c) for c in colors}
    bare_counts = {c: group_pixels(blank, c) for c in colors}
    # At least three group colours cover 200 pixels or more each (Skylab's modules and
    # arrays cover 1,500 to 3,000 each at 1200x800), 20 times what the page without the
    # station shows of them (none).
    seen = [c for c in colors if drawn[c] >= 200 and drawn[c] > 20 * (bare_counts[c] + 5)]
    assert len(seen) >= min(3, len(colors)), (drawn, bare_counts)
    assert sum(drawn.values()) > 5000, drawn


def test_dumped_dom_has_the_core_modes(run):
    from discus_ros.view import read_page_data
    dom = browser(run['page'], run['tmp'], '--dump-dom')
    assert 'data-discus-ready="1"' in dom, 'the page script did not finish drawing'
    doc = read_page_data(dom)
    status, out = quiet(['modes', EXAMPLE_MODEL, '--json'])
    assert status == 0
    core = json.loads(out)['modes']
    assert len(doc['modes']) == len(core) > 0
    options = []
    import html.parser

    class Options(html.parser.HTMLParser):
        inside = False

        def handle_starttag(self, tag, attrs):
            self.inside = tag == 'option'
            if self.inside:
                options.append([dict(attrs).get('value'), ''])

        def handle_data(self, data):
            if self.inside:
                options[-1][1] += data

        def handle_endtag(self, tag):
            self.inside = False

    Options().feed(dom.split('id="discus-mode"', 1)[1].split('</select>', 1)[0])
    assert len(options) == len(core)
    for page_mode, core_mode, (value, text) in zip(doc['modes'], core, options):
        f = core_mode['frequency_hz']
        assert page_mode['mode'] == core_mode['mode'] == int(value)
        # 4 significant digits: the label is the core's frequency rounded so.
        assert float(page_mode['frequency_label']) == float(f'{f:.4g}')
        assert page_mode['frequency_label'] == f'{f:#.4g}'.rstrip('.')
        assert abs(page_mode['frequency_hz'] - f) <= 5e-5 * f
        assert page_mode['description'] == core_mode['description']
        assert text == f'Mode {core_mode["mode"]}: {page_mode["frequency_label"]} Hz, ' \
                       f'{core_mode["description"]}'
    assert 'id="discus-replay"' in dom and doc['replay']['frames']


def recorded_positions(path):
    """Return frame -> (T, 3) recorded positions of a CSV file (the csv module)."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    frames = {name[:-2] for name in header if name.endswith('.x') and name != 'rigid_x'}
    return {f: np.array([[float(r[header.index(f'{f}.{c}')]) for c in 'xyz'] for r in body])
            for f in frames}, np.array([float(r[0]) for r in body])


@pytest.mark.parametrize('kind', ['csv', 'bag', 'json'])
def test_replay_puts_the_frames_where_the_run_recorded_them(run, kind):
    from discus_ros.commands.common import load_station
    from discus_ros.core.modes import solve_modes
    from discus_ros.scene import Scene
    from discus_ros.view import decode, read_replay, view_document
    scene = Scene(solve_modes(load_station(EXAMPLE_MODEL)).system)
    replay = read_replay(str(run[kind]), scene, max_samples=25)
    positions, times = recorded_positions(run['csv'])
    rest = scene.frames
    size = scene.size
    assert len(replay.frames) >= 5
    worst, peak = 0.0, 0.0
    for t, q in zip(replay.times_s, replay.coordinates):
        k = int(np.argmin(np.abs(times - t)))
        assert abs(times[k] - t) < 1e-9
        moved = scene.frame_displacements(q)
        for frame in replay.frames:
            recorded = positions[frame][k] - rest[frame]
            worst = max(worst, float(np.linalg.norm(moved[frame] - recorded)))
            peak = max(peak, float(np.linalg.norm(recorded)))
    # The fit is exact where the frames see the motion (the CSV against itself: ~1e-9 of the
    # peak); the bag and the JSON hold the full doubles, the CSV 10 significant digits: a
    # position |p| rounded by up to 5e-10 |p| a component. Bound: 1e-6 of the peak plus 10
    # times that rounding (measured 4.6e-9 m for the bag, 8.7e-8 m allowed).
    rounding = np.sqrt(3.0) * 5e-10 * max(float(np.max(np.abs(p))) for p in positions.values())
    assert peak > 1e-9 * size
    assert worst <= 1e-6 * peak + 10.0 * rounding, (worst, peak, rounding)
    assert replay.residual_m <= 1e-6 * peak
    if kind == 'json':
        assert len(replay.times_s) == 1 and replay.times_s[0] == pytest.approx(1.0)
    else:
        assert len(replay.times_s) == 25 and replay.samples_in_run == len(times)
    # The page's samples are the scene's displacements of those coordinates (int16: 3e-5 of
    # the peak, 1e-4 allowed).
    doc = view_document(solve_modes(scene.system.station), replay, scene)
    samples = decode(doc['replay']['samples'])
    expect = np.array([np.vstack(scene.displacements(q)) for q in replay.coordinates])
    assert samples.shape == expect.shape
    assert np.max(np.abs(samples - expect)) <= 1e-4 * np.max(np.abs(expect))


@pytest.mark.parametrize('make, message', [
    (lambda tmp: ['view', str(tmp / 'missing.yaml')], 'missing.yaml'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '--run', str(tmp / 'nothing.csv')],
     'nothing.csv: no such file'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '--run', str(write(tmp / 'bad.csv', 'a,b\n1,2\n'))],
     'bad.csv: not a discus simulate --csv file'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '--run',
                  str(write(tmp / 'other.csv', 'time,Foo.x\n0.1,2\n'))],
     'other.csv: no pose columns'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '--run', str(write(tmp / 'bad.json', '{"x": 1'))],
     'bad.json: not JSON'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '--run', str(write(tmp / 'run.txt', 'hello'))],
     'run.txt: --run takes'),
    (lambda tmp: ['view', EXAMPLE_MODEL, '-o', str(tmp / 'no' / 'where.html')],
     'does not exist'),
])
def test_bad_input_is_one_line_with_status_2(make, message, tmp_path, capsys):
    argv = make(tmp_path)
    if '-o' not in argv:
        argv += ['-o', str(tmp_path / 'page.html')]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err and err.startswith('discus: error: '), err
    assert not (tmp_path / 'page.html').exists()


def write(path, text):
    """Write ``text`` to ``path``; return the path."""
    path.write_text(text)
    return path
