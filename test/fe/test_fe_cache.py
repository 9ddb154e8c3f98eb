"""
The cache of reduced FE components (discus_ros.core.fe.cache).

A model file with an ``fe:`` source loads from the cache the second time: the
reduction is not run (it is made to fail), and the appendage is exactly the
one reduced (and still the FE reference's cantilever). A changed file, a
changed option, a corrupt entry, the cache turned off and a cache directory
that cannot be written are each handled.
"""

from discus_ros.core.fe import appendage as fe_appendage, cache as fe_cache
from discus_ros.core.model import load_model
from fe_harness import entries, same_appendage, station
from fe_reference import Cantilever
import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp


def test_second_load_is_served_from_the_cache(tmp_path, fe_reductions, monkeypatch):
    path, k, m, pts, _ = station(tmp_path)
    first = load_model(path).appendages[0]
    assert len(fe_reductions) == 1 and len(entries(tmp_path)) == 1

    def broken(*args, **kwargs):
        raise AssertionError('the reduction ran although the component is cached')
    monkeypatch.setattr(fe_appendage, 'load_component', broken)
    second = load_model(path).appendages[0]
    same_appendage(first, second)
    ref = Cantilever(k, m, pts)
    np.testing.assert_allclose(second.frequencies_hz, ref.omega[:4] / (2 * np.pi), rtol=1e-9)


def test_changed_contents_or_options_are_reduced_again(tmp_path, fe_reductions):
    path, k, m, pts, spec = station(tmp_path)
    first = load_model(path).appendages[0]
    # Same name, same size class, new contents: a stiffer beam, frequencies doubled.
    scipy.io.mmwrite(spec['stiffness'], sp.coo_matrix(4.0 * k), symmetry='symmetric')
    second = load_model(path).appendages[0]
    assert len(fe_reductions) == 2
    np.testing.assert_allclose(second.frequencies_hz, 2.0 * first.frequencies_hz, rtol=1e-9)
    # Another option of the same files (a damping ratio) is another entry.
    path, *_ = station(tmp_path, extra=', damping_ratio: 0.02')
    third = load_model(path).appendages[0]
    assert len(fe_reductions) == 3 and np.allclose(third.damping_ratios, 0.02)
    assert len(entries(tmp_path)) == 3


def test_corrupt_entry_is_recomputed(tmp_path, fe_reductions):
    path, *_ = station(tmp_path)
    first = load_model(path).appendages[0]
    (entry,) = entries(tmp_path)
    entry.write_text('{"key": "truncat')
    second = load_model(path).appendages[0]
    assert len(fe_reductions) == 2
    same_appendage(first, second)
    third = load_model(path).appendages[0]          # rewritten: served again
    assert len(fe_reductions) == 2
    same_appendage(first, third)


@pytest.mark.parametrize('how', ['off', 'unwritable'])
def test_cache_off_or_unwritable(tmp_path, fe_reductions, monkeypatch, how):
    path, *_ = station(tmp_path)
    if how == 'off':
        monkeypatch.setenv('DISCUS_FE_CACHE', 'off')
    else:
        (tmp_path / 'cache').write_text('a file where the cache directory would be')
    first = load_model(path).appendages[0]
    second = load_model(path).appendages[0]
    assert len(fe_reductions) == 2
    same_appendage(first, second)
    assert not fe_cache.store(fe_cache.component_key({'format': 'x'}, {}, None), {})


def test_missing_file_is_reported_before_anything_is_keyed(tmp_path, fe_reductions):
    from discus_ros.core.errors import ModelError
    path, *_ = station(tmp_path)
    (tmp_path / 'beam_M.mtx').unlink()
    with pytest.raises(ModelError) as info:
        load_model(path)
    assert 'beam_M.mtx' in str(info.value) and 'beam' in str(info.value)
    assert fe_reductions == [] and entries(tmp_path) == []
