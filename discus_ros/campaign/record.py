"""
What each run of a campaign records: the ``record:`` mapping of a campaign file.

:class:`Record` holds it; :func:`parse_record` checks the mapping (one-line errors naming
the file and the field, as :mod:`~discus_ros.campaign.spec`); :func:`with_internal_loads`
resolves ``internal_loads`` against the names of the model's internal loads.
"""

from dataclasses import dataclass, replace

from ..core.inputs import schema

RECORD_KEYS = {'frequencies', 'interface_loads', 'peak_times', 'pose_deflections', 'random',
               'internal_loads'}


@dataclass(frozen=True)
class Record:
    """
    What each run records.

    Attributes
    ----------
    frequencies : int
        Lowest elastic frequencies of the dispersed model as read (nothing docked), Hz.
    interface_loads : bool
        Peak magnitude of each interface load component over the run.
    peak_times : bool
        The time of each of those peaks.
    pose_deflections : tuple of str
        Frames whose peak deflection (translation m, rotation rad) from their nominal pose
        is recorded (on the output grid).
    random : RandomRecord or None
        RMS and worst-band margins of outputs to input PSDs
        (:mod:`~discus_ros.campaign.vibration`).
    internal_loads : tuple of str
        Appendage internal loads (``'<appendage>.<load>'``, from a load recovery matrix)
        whose peak magnitude over the run (and its time, with ``peak_times``) is recorded.

    """

    frequencies: int = 0
    interface_loads: bool = True
    peak_times: bool = True
    pose_deflections: tuple = ()
    random: object = None
    internal_loads: tuple = ()


def parse_record(data, top):
    """
    Return the :class:`Record` of a campaign's ``record:`` mapping.

    Its internal loads are resolved afterwards (:func:`with_internal_loads`: they need the
    model's names).
    """
    schema.check_keys(data, RECORD_KEYS, (), top, 'record.')
    freqs = schema.integer(data.get('frequencies', 0), top, 'record.frequencies', lo=0)
    loads = schema.boolean(data.get('interface_loads', True), top, 'record.interface_loads')
    times = schema.boolean(data.get('peak_times', True), top, 'record.peak_times')
    poses = data.get('pose_deflections', False)
    if poses is True:
        frames = ('*',)
    elif poses is False or poses is None:
        frames = ()
    elif isinstance(poses, list):
        frames = tuple(frame_name(p, top, f'record.pose_deflections[{k}]')
                       for k, p in enumerate(poses))
        if len(set(frames)) != len(frames):
            raise top.error('record.pose_deflections', 'a frame is given twice')
    else:
        raise top.error('record.pose_deflections',
                        f'expected true, false or a list of frames, got {schema.kind(poses)}')
    return Record(freqs, loads, times, frames)


def with_internal_loads(data, record, known, top):
    """Return ``record`` with the internal loads of ``record.internal_loads`` (true: all)."""
    value = data.get('internal_loads', False)
    field = 'record.internal_loads'
    if value is True:
        if not known:
            raise top.error(field, 'no appendage of the model has internal loads (a load '
                                   'recovery matrix, docs/fe-import.md)')
        return replace(record, internal_loads=tuple(known))
    if value is False or value is None:
        return record
    if not isinstance(value, list):
        raise top.error(field, f'expected true, false or a list of internal loads, got '
                               f'{schema.kind(value)}')
    names = []
    for k, name in enumerate(value):
        text = schema.text(name, top, f'{field}[{k}]')
        if text not in known:
            shown = ', '.join(known[:8]) + (', ...' if len(known) > 8 else '')
            raise top.error(f'{field}[{k}]', f"unknown internal load '{text[:80]}' "
                                             f"(internal loads: {shown or 'none'})")
        if text in names:
            raise top.error(f'{field}[{k}]', f"'{text}' is given twice")
        names.append(text)
    return replace(record, internal_loads=tuple(names))


def frame_name(value, top, field):
    """Check a frame name ``A`` or ``A/B`` of a record field; return it."""
    text = schema.text(value, top, field)
    if not all(schema.NAME_PATTERN.match(part) for part in text.split('/')):
        raise top.error(field, f'not a frame name: {text!r}')
    return text
