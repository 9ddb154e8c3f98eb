"""
The data of a station view: geometry, modes and a replay, as one JSON-ready document.

The page (:mod:`discus_ros.view.page`) embeds this document as
``<script type="application/json" id="discus-data">`` and draws everything from it, so the
page's numbers can be read back (:func:`~discus_ros.view.page.read_page_data`). Keys:

* ``format`` (``'discus-view/1'``), ``model`` (the station's name), ``source`` (its file),
  ``frame_id`` (the primary module: the frame of every point), ``size_m``, ``bounds_m``
  (2 x 3, the undeformed station);
* ``points``: the undeformed vertices of every body, flat ``[x0, y0, z0, x1, ...]`` (m,
  primary frame), and ``bodies``: per body ``component``, ``group``, ``kind``, ``shape``,
  ``color`` (``#rrggbb``: the group colour of the pictures), ``triangles`` (flat vertex
  indices into ``points``) and ``lines`` (polylines of vertex indices);
* ``modes``: per elastic mode ``mode`` (from 1), ``frequency_hz``, ``frequency_label`` (Hz,
  4 significant digits), ``description``, ``dominant`` (group), ``scale`` (the pictures'
  automatic magnification), ``hidden`` (what the drawing cannot show of it, or ``''``) and
  ``shape``: the displacement of every point for the mass-normalised shape (m), encoded;
* ``replay`` (or null): ``source``, ``times_s``, ``frames`` (the recorded frames fitted),
  ``residual_m``, ``scale`` and ``samples``: the displacement of every point per sample,
  encoded.

An encoded field (:func:`encode`) is ``{'dtype': 'int16', 'shape': [...], 'factor': f,
'data': base64}``: little-endian 16-bit integers ``k`` with value ``k * factor``, ``factor``
the peak over 32767 (a resolution of 3e-5 of the peak, far below a pixel).
"""

import base64

import numpy as np

from ..scene import mode_vector, Scene
from ..scene import visibility

FORMAT = 'discus-view/1'
_INT16 = 32767


def encode(values):
    """Return the int16 encoding of a float array (module docstring)."""
    values = np.asarray(values, dtype=float)
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    factor = peak / _INT16 if peak > 0.0 else 1.0
    ints = np.round(values / factor).astype('<i2')
    return {'dtype': 'int16', 'shape': list(values.shape), 'factor': factor,
            'data': base64.b64encode(ints.tobytes()).decode('ascii')}


def decode(field):
    """Return the float array of an :func:`encode` field."""
    ints = np.frombuffer(base64.b64decode(field['data']), dtype='<i2')
    return ints.astype(float).reshape(field['shape']) * float(field['factor'])


def _hex(color):
    return '#' + ''.join(f'{int(round(255 * min(max(c, 0.0), 1.0))):02x}' for c in color[:3])


def frequency_label(frequency_hz):
    """Return a frequency in Hz with 4 significant digits, trailing zeros kept (``'0.2070'``)."""
    text = f'{frequency_hz:#.4g}'
    mantissa, sep, exponent = text.partition('e')
    return mantissa.rstrip('.') + sep + exponent


def _round(values, digits=6):
    return [float(f'{v:.{digits}g}') for v in np.asarray(values, dtype=float).ravel()]


def view_document(result, replay=None, scene=None):
    """
    Return the document of a view (module docstring).

    Parameters
    ----------
    result : ModalResult
        The modes of the configuration viewed (:func:`~discus_ros.core.modes.solve_modes`).
    replay : Replay, optional
        A recorded run fitted to the same system (:func:`~discus_ros.view.read_replay`).
    scene : Scene, optional
        The scene of ``result.system`` (built when not given).

    """
    scene = scene if scene is not None else Scene(result.system)
    station = result.system.station
    offsets, points, bodies = [], [], []
    start = 0
    for body in scene.bodies:
        offsets.append(start)
        points.append(body.points)
        bodies.append({
            'component': body.component, 'group': body.group, 'kind': body.kind,
            'shape': body.shape, 'color': _hex(body.color),
            'triangles': [int(v) + start for v in np.asarray(body.triangles).ravel()],
            'lines': [[int(v) + start for v in line] for line in body.lines]})
        start += len(body.points)
    modes = []
    for d in result.descriptions():
        q = mode_vector(result, d.mode)
        u = np.vstack(scene.displacements(q)) if scene.bodies else np.zeros((0, 3))
        modes.append({
            'mode': int(d.mode), 'frequency_hz': float(d.frequency_hz),
            'frequency_label': frequency_label(d.frequency_hz), 'description': d.description,
            'dominant': d.dominant, 'scale': float(scene.auto_scale(q)),
            'hidden': visibility(scene, q).summary(), 'shape': encode(u)})
    doc = {
        'format': FORMAT, 'model': station.name, 'source': str(station.source),
        'frame_id': scene.frame_id, 'size_m': float(scene.size),
        'bounds_m': [_round(row) for row in scene.bounds],
        'points': _round(np.vstack(points)) if points else [],
        'bodies': bodies, 'modes': modes, 'replay': None,
        'rigid_body_modes': int(result.rigid_body_modes),
    }
    if replay is not None:
        doc['replay'] = _replay_entry(scene, replay)
    return doc


def _replay_entry(scene, replay):
    """Return the ``replay`` entry: the displacement of every point per sample."""
    samples = np.array([np.vstack(scene.displacements(q)) if scene.bodies else np.zeros((0, 3))
                        for q in replay.coordinates])
    scales = [scene.auto_scale(q) for q in replay.coordinates]
    scales = [s for s in scales if s > 0.0]
    return {'source': replay.source, 'times_s': _round(replay.times_s, 9),
            'frames': list(replay.frames), 'residual_m': replay.residual_m,
            'samples_in_run': int(replay.samples_in_run),
            'scale': float(min(scales)) if scales else 0.0, 'samples': encode(samples)}
