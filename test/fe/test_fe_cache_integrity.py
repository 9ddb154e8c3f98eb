"""
An FE cache entry is used only when it is intact; anything else is reduced again.

Each entry is damaged as a disk, an editor or another program would damage it (one digit
of a frequency, truncated, extended, oversized, NaN, wrong shapes, nested 100,000 deep,
replaced by a symbolic link to /dev/zero, a FIFO, a directory) or forged with a digest
recomputed by the documented rule (docs/fe-import.md), so that only the field checks can
refuse it. Every time the model loads as without a cache: the reduction runs again, the
appendage equals the one of an uncached load exactly (and the FE reference's cantilever),
the model file's mount stays, the entry is rewritten and served on the next load.
"""

import hashlib
import json
import math
import os
import threading

from discus_ros.core.model import load_model
from fe_harness import entries, same_appendage, station
from fe_reference import Cantilever
import numpy as np
import pytest


def digest(key, fields):
    """Return the documented digest of an entry: SHA-256 of the key, newline, canonical JSON."""
    text = json.dumps(fields, sort_keys=True, separators=(',', ':'), allow_nan=False)
    return hashlib.sha256(f'{key}\n{text}'.encode()).hexdigest()


def forged(change):
    """Return a damage that changes the fields and recomputes the digest (a valid envelope)."""
    def damage(text):
        entry = json.loads(text)
        change(entry['fields'])
        entry['digest'] = digest(entry['key'], entry['fields'])
        return json.dumps(entry)
    return damage


def edit_digit(text):
    """Change one digit of the first frequency (the text stays valid JSON)."""
    at = text.index('"frequencies_hz": [') + len('"frequencies_hz": [')
    while not text[at].isdigit() or text[at] == '0':
        at += 1
    return text[:at] + str(int(text[at]) % 9 + 1) + text[at + 1:]


def extra_mount(fields):
    fields['mount'] = {'position': [9.0, 9.0, 9.0]}


def nan_frequency(text):
    entry = json.loads(text)
    entry['fields']['modes']['frequencies_hz'][0] = math.nan
    return json.dumps(entry)                      # 'NaN' in the text, the digest unchanged


def nested(text):
    entry = json.loads(text)
    return text.replace(json.dumps(entry['fields']['inertia']),
                        '[' * 100000 + '1.0' + ']' * 100000)


def short_row(fields):
    fields['modes']['participation'][0] = fields['modes']['participation'][0][:5]


def old_layout(text):
    entry = json.loads(text)
    return json.dumps({'key': entry['key'], 'fields': entry['fields']})


#: Damages of the entry's text (each must be refused and the entry rewritten).
DAMAGES = {
    'one digit of a frequency': edit_digit,
    'truncated': lambda text: text[:len(text) // 2],
    'empty': lambda text: '',
    'binary': lambda text: '\x00\xff' * 100,
    'extended: a key beside the fields': lambda text: text[:-1] + ', "mount": {}}',
    'extended: a mount among the fields': forged(extra_mount),
    'extended: a mode field': forged(lambda f: f['modes'].update(extra=[1.0])),
    'a field missing': forged(lambda f: f.pop('inertia')),
    'NaN': nan_frequency,
    'mass 0': forged(lambda f: f.update(mass=0.0)),
    'a negative modal mass': forged(lambda f: f['modes']['modal_masses'].__setitem__(0, -1.0)),
    'wrong shape: a participation row of 5': forged(short_row),
    'wrong shape: a mode more than the labels': forged(
        lambda f: f['modes']['frequencies_hz'].append(1e3)),
    'wrong shape: a node shape row missing': forged(lambda f: f['nodes'][0]['shapes'].pop()),
    'a string for a number': forged(lambda f: f['center_of_mass'].__setitem__(0, '0.5')),
    'frequencies out of order': forged(lambda f: f['modes']['frequencies_hz'].reverse()),
    'nested 100,000 deep': nested,
    'the layout of format 1': old_layout,
}


def reference(tmp_path, monkeypatch, fe_reductions):
    """Load the model once without a cache; return (model file, its appendage)."""
    path, k, m, pts, _ = station(tmp_path)
    monkeypatch.setenv('DISCUS_FE_CACHE', 'off')
    uncached = load_model(path).appendages[0]
    monkeypatch.delenv('DISCUS_FE_CACHE')
    ref = Cantilever(k, m, pts)
    np.testing.assert_allclose(uncached.frequencies_hz, ref.omega[:4] / (2 * np.pi), rtol=1e-9)
    load_model(path)                                    # the entry written
    del fe_reductions[:]
    return path, uncached


def reduced_again_and_rewritten(path, uncached, fe_reductions, tmp_path):
    appendage = load_model(path).appendages[0]
    assert len(fe_reductions) == 1                       # the reduction ran again
    same_appendage(appendage, uncached)
    np.testing.assert_array_equal(appendage.mount_position, [1.0, 0.0, 0.0])
    (entry,) = entries(tmp_path)
    assert entry.is_file() and not entry.is_symlink()
    again = load_model(path).appendages[0]
    assert len(fe_reductions) == 1                       # served from the rewritten entry
    same_appendage(again, uncached)


@pytest.mark.parametrize('damage', list(DAMAGES.values()), ids=list(DAMAGES))
def test_damaged_entry_is_reduced_again(tmp_path, monkeypatch, fe_reductions, damage):
    path, uncached = reference(tmp_path, monkeypatch, fe_reductions)
    (entry,) = entries(tmp_path)
    text = entry.read_text()
    damaged = damage(text)
    assert damaged != text
    entry.write_text(damaged)
    reduced_again_and_rewritten(path, uncached, fe_reductions, tmp_path)


def test_forged_entry_would_be_used_without_the_damage(tmp_path, monkeypatch, fe_reductions):
    """The forging rule is the one the cache uses: an unchanged forged entry is served."""
    path, uncached = reference(tmp_path, monkeypatch, fe_reductions)
    (entry,) = entries(tmp_path)
    entry.write_text(forged(lambda f: None)(entry.read_text()))
    same_appendage(load_model(path).appendages[0], uncached)
    assert fe_reductions == []


def test_oversized_entry_is_not_read(tmp_path, monkeypatch, fe_reductions):
    """A valid entry padded beyond the size limit (DISCUS_MAX_FILE_MB: 1 MiB) is not read."""
    monkeypatch.setenv('DISCUS_MAX_FILE_MB', '1')
    path, uncached = reference(tmp_path, monkeypatch, fe_reductions)
    (entry,) = entries(tmp_path)
    entry.write_text(entry.read_text() + ' ' * 2 ** 20)    # still valid JSON, digest intact
    reduced_again_and_rewritten(path, uncached, fe_reductions, tmp_path)


@pytest.mark.parametrize('kind', ['symlink to /dev/zero', 'FIFO', 'symlink to a FIFO',
                                  'directory'])
def test_special_file_as_entry_never_blocks(tmp_path, monkeypatch, fe_reductions, kind):
    path, uncached = reference(tmp_path, monkeypatch, fe_reductions)
    (entry,) = entries(tmp_path)
    entry.unlink()
    if kind == 'symlink to /dev/zero':
        os.symlink('/dev/zero', entry)
    elif kind == 'FIFO':
        os.mkfifo(entry)
    elif kind == 'symlink to a FIFO':
        os.mkfifo(tmp_path / 'pipe')
        os.symlink(tmp_path / 'pipe', entry)
    else:
        entry.mkdir()
    done = {}

    def load():
        done['appendage'] = load_model(path).appendages[0]
    worker = threading.Thread(target=load, daemon=True)
    worker.start()
    worker.join(60.0)                   # a bounded wait: a FIFO opened would block for ever
    if worker.is_alive():
        os.close(os.open(entry, os.O_WRONLY | os.O_NONBLOCK))     # release it
        pytest.fail(f'the load blocked on a {kind} entry')
    same_appendage(done['appendage'], uncached)
    assert len(fe_reductions) == 1
    if kind == 'directory':                 # cannot be replaced: reduced each time, no error
        same_appendage(load_model(path).appendages[0], uncached)
        assert len(fe_reductions) == 2
    else:
        assert entry.is_file() and not entry.is_symlink()
        same_appendage(load_model(path).appendages[0], uncached)
        assert len(fe_reductions) == 1


def test_foreign_entry_under_this_key_is_refused(tmp_path, monkeypatch, fe_reductions):
    """Another component's intact entry renamed to this key: its key does not match."""
    path, uncached = reference(tmp_path, monkeypatch, fe_reductions)
    (entry,) = entries(tmp_path)
    (tmp_path / 'other').mkdir()
    other, *_ = station(tmp_path / 'other', extra=', damping_ratio: 0.02')
    load_model(other)
    foreign = next(e for e in entries(tmp_path) if e != entry)
    entry.write_text(foreign.read_text())
    del fe_reductions[:]
    same_appendage(load_model(path).appendages[0], uncached)
    assert len(fe_reductions) == 1
    same_appendage(load_model(path).appendages[0], uncached)
    assert len(fe_reductions) == 1
