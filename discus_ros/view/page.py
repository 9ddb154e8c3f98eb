"""
The station view as one self-contained HTML page (plotly, its JavaScript inline).

:func:`page_html` turns a view document (:mod:`discus_ros.view.document`) into a page that
needs no network: plotly.js is embedded (``plotly.offline.get_plotlyjs``), the figure (one
``mesh3d`` trace per colour for the surfaces, one ``scatter3d`` per colour for the outlines
and stick figures, the undeformed station in light grey) is built by plotly's Python
figure classes, and the document itself is embedded as
``<script type="application/json" id="discus-data">``. A small script on the page lists the
modes in the selector ``#discus-mode`` (``Mode N: F Hz, description``), animates the
selected mode (24 frames a cycle: ``points + gain * scale * sin(phase) * shape``), replays
the recorded run (``#discus-replay``, one frame per sample, the time slider
``#discus-time``), and sets ``data-discus-ready="1"`` on ``<body>`` once plotly has drawn.

Plotly is imported when a page is made, never at import.
"""

import json

import numpy as np

from ..core.errors import DiscusError, InputError

#: Frames of a mode's cycle in the animation.
CYCLE_FRAMES = 24
#: Margin around the undeformed station (fraction of its size): room for the deformation.
MARGIN = 0.1
GHOST_COLOR = '#c8c8c8'


def require_plotly():
    """Return (plotly.graph_objects, plotly.offline), imported lazily."""
    try:
        import plotly.graph_objects as go
        import plotly.offline as offline
    except ImportError:
        raise DiscusError('discus view needs plotly (pip install plotly, or .[view])') from None
    return go, offline


def _traces(doc):
    """
    Return the plotly traces (dicts) of the document and their point indices.

    Per trace, the vertex indices (into ``doc['points']``) of its x, y, z lists, -1 for a
    gap between polylines.
    """
    points = np.asarray(doc['points'], dtype=float).reshape(-1, 3)
    by_color = {}
    for body in doc['bodies']:
        entry = by_color.setdefault(body['color'], {'triangles': [], 'lines': [],
                                                    'names': []})
        entry['triangles'].extend(body['triangles'])
        entry['lines'].extend(body['lines'])
        if body['component'] not in entry['names']:
            entry['names'].append(body['component'])
    traces, maps = [], []

    def xyz(index):
        idx = np.asarray(index, dtype=int)
        out = points[np.maximum(idx, 0)]
        return [[None if k < 0 else float(v) for k, v in zip(idx, out[:, c])]
                for c in range(3)]

    ghost = []
    for body in doc['bodies']:
        for line in body['lines']:
            ghost.extend(list(line) + [-1])
    if ghost:
        x, y, z = xyz(ghost)
        traces.append({'type': 'scatter3d', 'mode': 'lines', 'x': x, 'y': y, 'z': z,
                       'name': 'undeformed', 'hoverinfo': 'skip',
                       'line': {'color': GHOST_COLOR, 'width': 2}})
        maps.append(None)
    for color, entry in by_color.items():
        label = ', '.join(entry['names'])
        if entry['triangles']:
            tri = np.asarray(entry['triangles'], dtype=int).reshape(-1, 3)
            used, local = np.unique(tri, return_inverse=True)
            local = local.reshape(-1, 3)
            x, y, z = xyz(used)
            traces.append({'type': 'mesh3d', 'x': x, 'y': y, 'z': z,
                           'i': local[:, 0].tolist(), 'j': local[:, 1].tolist(),
                           'k': local[:, 2].tolist(), 'color': color, 'opacity': 1.0,
                           'flatshading': True, 'name': label, 'hovertext': label,
                           'hoverinfo': 'text',
                           'lighting': {'ambient': 0.75, 'diffuse': 0.5, 'specular': 0.05}})
            maps.append(used.tolist())
        if entry['lines']:
            index = []
            for line in entry['lines']:
                index.extend(list(line) + [-1])
            x, y, z = xyz(index)
            traces.append({'type': 'scatter3d', 'mode': 'lines', 'x': x, 'y': y, 'z': z,
                           'name': label, 'hovertext': label, 'hoverinfo': 'text',
                           'line': {'color': color, 'width': 6}})
            maps.append(index)
    return traces, maps


def _layout(doc):
    """Return the plotly layout: fixed axis ranges around the station (no rescaling)."""
    lo, hi = (np.asarray(b, dtype=float) for b in doc['bounds_m'])
    size = float(doc['size_m'])
    center = 0.5 * (lo + hi)
    half = np.maximum(0.5 * (hi - lo), 0.05 * size) + MARGIN * size
    ratio = half / np.max(half)
    axes = {}
    for k, name in enumerate('xyz'):
        axes[f'{name}axis'] = {'range': [float(center[k] - half[k]), float(center[k] + half[k])],
                               'title': {'text': f'{name} (m)'}, 'autorange': False,
                               'backgroundcolor': '#ffffff', 'gridcolor': '#e0e0e0',
                               'zerolinecolor': '#b0b0b0', 'showbackground': True}
    return {'scene': dict(axes, aspectmode='manual',
                          aspectratio={'x': float(ratio[0]), 'y': float(ratio[1]),
                                       'z': float(ratio[2])},
                          camera={'eye': {'x': 1.05, 'y': -1.05, 'z': 0.65}}),
            'margin': {'l': 0, 'r': 0, 't': 0, 'b': 0}, 'showlegend': False,
            'paper_bgcolor': '#ffffff', 'uirevision': 'discus', 'template': 'none'}


_STYLE = """
body { font-family: sans-serif; margin: 0; background: #ffffff; color: #222222; }
#discus-bar { padding: 6px 10px; border-bottom: 1px solid #dddddd; }
#discus-bar select, #discus-bar button, #discus-bar input { font-size: 14px; margin-right: 8px; }
#discus-title { font-weight: bold; margin-right: 12px; }
#discus-info { padding: 2px 10px; font-size: 13px; min-height: 1.2em; }
#discus-hidden { padding: 0 10px; font-size: 13px; color: #9a3a3a; min-height: 1.2em; }
#discus-plot { width: 100%; height: calc(100vh - 110px); min-height: 300px; }
"""

_SCRIPT = r"""
(function () {
  'use strict';
  var data = JSON.parse(document.getElementById('discus-data').textContent);
  var figure = JSON.parse(document.getElementById('discus-figure').textContent);
  var maps = JSON.parse(document.getElementById('discus-traces').textContent);
  var CYCLE = %(cycle)d;
  var P = data.points;
  function decode(f) {
    var bin = atob(f.data), n = bin.length / 2, out = new Float64Array(n);
    for (var i = 0; i < n; i++) {
      var v = bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8);
      if (v >= 32768) { v -= 65536; }
      out[i] = v * f.factor;
    }
    return out;
  }
  var select = document.getElementById('discus-mode');
  data.modes.forEach(function (m) {
    var o = document.createElement('option');
    o.value = String(m.mode);
    o.textContent = 'Mode ' + m.mode + ': ' + m.frequency_label + ' Hz, ' + m.description;
    select.appendChild(o);
  });
  var shapes = {}, replay = data.replay, samples = null, perSample = P.length;
  var state = {what: data.modes.length ? 'mode' : (replay ? 'replay' : 'none'),
               mode: data.modes.length ? data.modes[0].mode : 0, tick: 0, playing: true};
  var info = document.getElementById('discus-info');
  var hidden = document.getElementById('discus-hidden');
  var slider = document.getElementById('discus-time');
  var gain = document.getElementById('discus-gain');
  var play = document.getElementById('discus-play');
  var replayButton = document.getElementById('discus-replay');
  var plot = document.getElementById('discus-plot');
  var traceIds = [];
  maps.forEach(function (m, k) { if (m !== null) { traceIds.push(k); } });
  function modeEntry(n) {
    for (var i = 0; i < data.modes.length; i++) {
      if (data.modes[i].mode === n) { return data.modes[i]; }
    }
    return null;
  }
  function field() {
    if (state.what === 'mode') {
      if (!shapes[state.mode]) { shapes[state.mode] = decode(modeEntry(state.mode).shape); }
      return shapes[state.mode];
    }
    if (state.what === 'replay') {
      if (!samples) { samples = decode(replay.samples); }
      return samples;
    }
    return null;
  }
  function draw() {
    var u = field(), amp = 0, base = 0, g = Number(gain.value);
    if (!isFinite(g)) { g = 1; }
    if (state.what === 'mode') {
      amp = g * modeEntry(state.mode).scale * Math.sin(2 * Math.PI * state.tick / CYCLE);
    } else if (state.what === 'replay') {
      amp = g * replay.scale;
      base = perSample * state.tick;
      slider.value = String(state.tick);
    }
    if (!u || !traceIds.length) { return; }
    var xs = [], ys = [], zs = [];
    traceIds.forEach(function (k) {
      var idx = maps[k], x = new Array(idx.length), y = new Array(idx.length),
        z = new Array(idx.length);
      for (var i = 0; i < idx.length; i++) {
        var p = idx[i];
        if (p < 0) { x[i] = y[i] = z[i] = null; continue; }
        x[i] = P[3 * p] + amp * u[base + 3 * p];
        y[i] = P[3 * p + 1] + amp * u[base + 3 * p + 1];
        z[i] = P[3 * p + 2] + amp * u[base + 3 * p + 2];
      }
      xs.push(x); ys.push(y); zs.push(z);
    });
    Plotly.restyle(plot, {x: xs, y: ys, z: zs}, traceIds);
  }
  function describe() {
    var g = Number(gain.value) || 1;
    if (state.what === 'mode') {
      var m = modeEntry(state.mode);
      info.textContent = 'Mode ' + m.mode + ': ' + m.frequency_label + ' Hz, ' +
        m.description + ' (dominant: ' + m.dominant + '); shape magnified ' +
        (g * m.scale).toPrecision(3) + ' x (mass-normalised)';
      hidden.textContent = m.hidden;
      slider.style.display = 'none';
    } else if (state.what === 'replay') {
      var t = replay.times_s[state.tick];
      info.textContent = 'Recorded run ' + replay.source + ': t = ' + t.toPrecision(4) +
        ' s (sample ' + (state.tick + 1) + ' of ' + replay.times_s.length +
        '), deformation magnified ' + (g * replay.scale).toPrecision(3) +
        ' x; frames fitted: ' + replay.frames.length;
      hidden.textContent = '';
      slider.style.display = '';
    } else {
      info.textContent = 'No elastic modes.';
    }
  }
  function step() {
    if (!state.playing) { return; }
    if (state.what === 'mode') {
      state.tick = (state.tick + 1) %% CYCLE;
    } else if (state.what === 'replay') {
      state.tick = (state.tick + 1) %% replay.times_s.length;
    }
    describe();
    draw();
  }
  select.addEventListener('change', function () {
    state.what = 'mode'; state.mode = Number(select.value); state.tick = 0;
    describe(); draw();
  });
  play.addEventListener('click', function () {
    state.playing = !state.playing;
    play.textContent = state.playing ? 'Pause' : 'Play';
  });
  gain.addEventListener('change', function () { describe(); draw(); });
  if (replay) {
    slider.max = String(replay.times_s.length - 1);
    replayButton.addEventListener('click', function () {
      state.what = 'replay'; state.tick = 0; describe(); draw();
    });
    slider.addEventListener('input', function () {
      state.what = 'replay'; state.tick = Number(slider.value); state.playing = false;
      play.textContent = 'Play'; describe(); draw();
    });
  } else {
    replayButton.style.display = 'none';
  }
  describe();
  Plotly.newPlot(plot, figure.data, figure.layout,
                 {responsive: true, displaylogo: false}).then(function () {
    draw();
    document.body.setAttribute('data-discus-ready', '1');
    setInterval(step, 50);
  });
})();
"""


def _json_script(element_id, value, kind='application/json'):
    """Return a ``<script>`` element holding ``value`` as JSON (``</`` escaped)."""
    text = json.dumps(value, allow_nan=False, separators=(',', ':')).replace('</', '<\\/')
    return f'<script type="{kind}" id="{element_id}">{text}</script>'


def page_html(doc):
    """Return the HTML text of the view of document ``doc`` (self-contained)."""
    import html
    go, offline = require_plotly()
    traces, maps = _traces(doc)
    fig = go.Figure(data=traces, layout=_layout(doc))
    figure = json.loads(fig.to_json())
    title = html.escape(f'{doc["model"]}: modes and deformation')
    note = html.escape(f'{len(doc["modes"])} elastic modes; frame {doc["frame_id"]} '
                       f'(m); source {doc["source"]}')
    return '\n'.join([
        '<!DOCTYPE html>', '<html lang="en">', '<head>', '<meta charset="utf-8">',
        f'<title>{title}</title>', f'<style>{_STYLE}</style>',
        f'<script type="text/javascript">{offline.get_plotlyjs()}</script>', '</head>',
        '<body>', '<div id="discus-bar">', f'<span id="discus-title">{title}</span>',
        '<label>Mode <select id="discus-mode"></select></label>',
        '<button id="discus-play" type="button">Pause</button>',
        '<button id="discus-replay" type="button">Replay run</button>',
        '<label>Magnification x <input id="discus-gain" type="number" value="1" min="0" '
        'step="0.5" style="width: 5em"></label>',
        '<input id="discus-time" type="range" min="0" max="0" value="0" '
        'style="width: 30%">',
        f'<div style="font-size: 12px; color: #666666">{note}</div>', '</div>',
        '<div id="discus-info"></div>', '<div id="discus-hidden"></div>',
        '<div id="discus-plot"></div>',
        _json_script('discus-data', doc), _json_script('discus-figure', figure),
        _json_script('discus-traces', maps),
        f'<script type="text/javascript">{_SCRIPT % {"cycle": CYCLE_FRAMES}}</script>',
        '</body>', '</html>', ''])


def write_page(doc, path):
    """Write the page of ``doc`` to ``path`` (InputError when it cannot); return the path."""
    text = page_html(doc)
    try:
        with open(path, 'w', encoding='utf-8') as fh:
            fh.write(text)
    except OSError as exc:
        raise InputError(f'{path}: cannot write: {exc.strerror or exc}') from None
    return path


def read_page_data(source):
    """
    Return the ``discus-data`` document of a page: an HTML file's path or its text.

    The page written by :func:`write_page`, or the DOM a browser dumps of it.
    """
    import html.parser
    text = source
    if len(source) < 4096 and '<' not in source:
        try:
            with open(source, encoding='utf-8') as fh:
                text = fh.read()
        except OSError as exc:
            raise InputError(f'{source}: cannot read: {exc.strerror or exc}') from None

    class _Finder(html.parser.HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.inside, self.parts = False, []

        def handle_starttag(self, tag, attrs):
            if tag == 'script' and dict(attrs).get('id') == 'discus-data':
                self.inside = True

        def handle_endtag(self, tag):
            if tag == 'script':
                self.inside = False

        def handle_data(self, data):
            if self.inside:
                self.parts.append(data)

    finder = _Finder()
    finder.feed(text)
    if not finder.parts:
        raise InputError('no <script id="discus-data"> element: not a discus view page')
    return json.loads(''.join(finder.parts))
