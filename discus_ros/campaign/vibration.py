r"""
Random vibration as a recorded quantity of a campaign run (``record.random``).

.. code-block:: yaml

    record:
      random:
        inputs: [{input: 'OWS:fz', psd: crew_exercise_psd.csv}]   # files relative to the campaign
        outputs: ['acceleration:Canister/center:ax,az', 'load:ATM:fz']
        limit: iss_vibratory_limit.csv                           # optional

For every run, on the dispersed model as read (nothing docked, the initial angles, the
campaign's damping and modes), the plant from the inputs to the outputs
(:func:`~discus_ros.core.plant.plant`) and the exact random response to the PSDs
(:func:`~discus_ros.core.vibration.random_response`, uncorrelated inputs): per output
signal (``acceleration:Canister/center.az``) the columns ``rms_<signal>`` (SI) and, with a
limit that applies to the output, ``worst_margin_<signal>`` (allowed over response RMS in the
worst one-third-octave band) and ``worst_band_hz_<signal>`` (its nominal centre).
"""

from dataclasses import dataclass
import os

from ..core.inputs import schema

_KEYS = {'inputs', 'outputs', 'limit'}


@dataclass(frozen=True)
class RandomRecord:
    """
    What ``record.random`` asks for, checked.

    Attributes
    ----------
    inputs : tuple of str
        Input specs (``'OWS:fz'``).
    spectra : tuple of Psd
        One per input component, in the plant's input order.
    outputs : tuple of str
        Output specs as written.
    names : tuple of str
        The plant's output signal names.
    limit : Limit or None
        The band limit.
    limited : tuple of bool
        Per output, whether the limit applies to it.
    files : tuple of str
        The files read (the fingerprint's).

    """

    inputs: tuple
    spectra: tuple
    outputs: tuple
    names: tuple
    limit: object
    limited: tuple
    files: tuple

    @property
    def columns(self):
        """Return the table's columns of this record."""
        cols = [f'rms_{n}' for n in self.names]
        for n, lim in zip(self.names, self.limited):
            if lim:
                cols += [f'worst_margin_{n}', f'worst_band_hz_{n}']
        return cols

    def fingerprint(self):
        """Return what determines the columns' values (for the campaign's fingerprint)."""
        return [list(self.inputs), list(self.outputs), list(self.files),
                [[s.frequencies_hz.tolist(), s.values.tolist()] for s in self.spectra],
                None if self.limit is None else [self.limit.centers_hz.tolist(),
                                                 self.limit.rms.tolist()]]


def parse_random(data, top, base, station, options):
    """
    Return the :class:`RandomRecord` of ``record.random`` (None when absent).

    Raises
    ------
    ModelError
        A wrong field, a bad PSD or limit file, an unknown frame or output (naming the field).

    """
    if data is None:
        return None
    from ..core.errors import DiscusError, ModelError
    from ..core.plant import parse_input, plant
    from ..core.vibration import check_applies, read_limit, read_psd
    where = 'record.random'
    schema.check_keys(data, _KEYS, ('inputs', 'outputs'), top, where + '.')
    items = data['inputs']
    if not isinstance(items, list) or not items:
        raise top.error(f'{where}.inputs', 'expected a non-empty list of {input, psd}')
    inputs, spectra, files = [], [], []
    for k, item in enumerate(items):
        field = f'{where}.inputs[{k}]'
        if not isinstance(item, dict) or set(item) != {'input', 'psd'}:
            raise top.error(field, 'expected a mapping {input: FRAME[:COMPONENTS], psd: FILE}')
        spec = schema.text(item['input'], top, f'{field}.input')
        path = schema.text(item['psd'], top, f'{field}.psd')
        path = path if os.path.isabs(path) else os.path.join(base, path)
        try:
            comps = parse_input(spec)[1]
        except DiscusError as exc:
            raise top.error(f'{field}.input', str(exc)) from None
        psd = read_psd(path)
        inputs.append(spec)
        spectra += [psd] * len(comps)
        files.append(path)
    outputs = data['outputs']
    if not isinstance(outputs, list) or not outputs:
        raise top.error(f'{where}.outputs', 'expected a non-empty list of KIND:NAME[:COMPONENTS]')
    outputs = [schema.text(o, top, f'{where}.outputs[{k}]') for k, o in enumerate(outputs)]
    try:
        p = plant(station, inputs, outputs, **options)
    except ModelError:
        raise
    except DiscusError as exc:
        raise top.error(where, str(exc)) from None
    limit = None
    limited = [False] * len(p.output_names)
    if data.get('limit') is not None:
        path = schema.text(data['limit'], top, f'{where}.limit')
        path = path if os.path.isabs(path) else os.path.join(base, path)
        limit = read_limit(path)
        try:
            limited = check_applies(limit, p.output_names)
        except DiscusError as exc:
            raise top.error(f'{where}.limit', str(exc)) from None
        files.append(path)
    return RandomRecord(tuple(inputs), tuple(spectra), tuple(outputs), tuple(p.output_names),
                        limit, tuple(limited), tuple(files))


def random_quantities(record, station, options):
    """Return the row values of ``record`` for one (dispersed) station, in column order."""
    from ..core.plant import plant
    from ..core.vibration import band_margins, random_response
    p = plant(station, list(record.inputs), list(record.outputs), **options)
    result = random_response(p, list(record.spectra), points=2)
    out = [float(v) for v in result.rms]
    if record.limit is not None:
        margins = band_margins(result, record.limit)
        for o, lim in enumerate(record.limited):
            if not lim:
                continue
            k = margins.worst[o]
            if k is None:
                out += [None, None]
            else:
                ratio = float(margins.ratio[k, o])
                out += [ratio if ratio != float('inf') else None,
                        float(result.bands.nominal_hz[k])]
    return out
