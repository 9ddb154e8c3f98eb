"""
Loading and writing big models fast (issue 16 point 3) without changing what is read or written.

* the YAML fast path (numeric flow sequences converted outside the parser, plain decimal
  numbers resolved and built directly) gives the same document as the general loader,
  YAML 1.1 integers (octal, hex, underscores, sexagesimal) and the YAML 1.2 float rule
  included, and the same messages for malformed files;
* numbers inside strings, comments and block scalars stay text;
* the streamed JSON of ``discus modes --json`` is byte for byte ``json.dumps(indent=2)``.
"""

import copy
import io
import json

from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import config_file, yamlio
from discus_ros.core.model import load_model, model_from_dict
from discus_ros.core.modes import solve_modes
from discus_ros.core.modes.json_text import Shares, write_json
import numpy as np
import pytest
import yaml

TRICKY = """\
name: tricky
a: [1, 017, 0x1F, 1_000, 1.5, 1e5, 2.0e8, .5, -.inf, .nan, 1:30, 1:30.5, 1_, 0_17]
b: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
c: '[1.0, 2.0, 3.0, 4.0, 5.0]'
d: |
  [1.0, 2.0, 3.0, 4.0]
# [1.0, 2.0, 3.0, 4.0]
e: text
  [1.0, 2.0, 3.0, 4.0, 6.0]
f: &row [1.0, -2.5e-3, +3, -0, 0.0, 5.]
g: *row
h: [[1.0, 2.0, 3.0, 4.0], [1, 2, 3, 4], [0, 0, 0, 0]]
i: [1.0,
    2.0, 3.0,
  4.0]
j: [!!float 1, 2.0, 3.0, 4.0, 5.0]
k:
- 1
- 017
- 1e-10
- x
"""


def general(text):
    """Parse with the package's loader class alone (no numeric fast path)."""
    return yaml.load(text, Loader=yamlio.yaml_loader())


def reference(text):
    """Parse with PyYAML's plain safe loader plus the YAML 1.2 float rule (no fast path)."""
    loader = type('Reference', (yaml.SafeLoader,), {})
    loader.add_implicit_resolver('tag:yaml.org,2002:float', yamlio.FLOAT_WITH_EXPONENT,
                                 list('-+0123456789.'))
    return yaml.load(text, Loader=loader)


def test_tricky_numbers_read_as_before():
    fast = yamlio.parse_yaml(TRICKY)
    assert repr(fast) == repr(reference(TRICKY)) == repr(general(TRICKY))
    assert fast['a'][1] == 15 and fast['a'][2] == 31 and fast['a'][3] == 1000
    assert fast['c'] == '[1.0, 2.0, 3.0, 4.0, 5.0]' and fast['d'] == '[1.0, 2.0, 3.0, 4.0]\n'
    assert fast['e'] == 'text [1.0, 2.0, 3.0, 4.0, 6.0]'
    assert fast['f'] is fast['g']                     # an alias is the same list
    assert [type(v) for v in fast['f']] == [float, float, int, int, float, float]


def test_the_fast_path_is_taken_and_rejected_where_it_must():
    assert yamlio._fast_load('a: [1.0, 2.0, 3.0, 4.0]\n') == {'a': [1.0, 2.0, 3.0, 4.0]}
    # Short sequences too (3-vectors, a single number), ints kept ints.
    text = 'a: [1.0, 2, -3e2]\nb: [5]\nc: [[0.5, 1], [2, 3.5]]\nd: {e: [1, 2]}\n'
    assert len(yamlio._numeric_blocks(text)[2]) == 5
    fast = yamlio._fast_load(text)
    assert repr(fast) == repr(reference(text)) and _types(fast) == _types(reference(text))
    # Inside a block scalar, a swapped sequence is never built: the general parse runs.
    assert yamlio._fast_load('a: |\n  [1.0, 2.0, 3.0, 4.0]\n') is None
    # A document that already uses the placeholder's tag gets another one.
    text = 'a: !n0x 3\nb: [1.0, 2.0, 3.0, 4.0]\n'
    with pytest.raises(ModelError, match='could not determine a constructor'):
        yamlio.parse_yaml(text)


MATRICES = {
    'compact': 'a:\n  m:\n  - [1.0, 2, 3, 4]\n  - [5, 6, 7.5,\n    8]\n  b: 1\n',
    'deeper': 'a:\n  m:\n    - [1.0, 2, 3, 4]\n    - [5, 6, 7.5, 8]\n  b: 1\n',
    'top': '- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n',
    'two': 'm:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\nn:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n',
    'anchor': 'm: &x\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\nn: *x\n',
    'mixed': 'm:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n- foo\n',
    'comment': 'm:\n- [1.0, 2, 3, 4]\n# c\n- [5, 6, 7.5, 8]\nb: 2\n',
    'trailing': 'm:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8] # x\nb: 2\n',
    'nested': 'm:\n- - [1.0, 2, 3, 4]\n  - [5, 6, 7.5, 8]\n  - [9, 6, 7.5, 8]\nb: 2\n',
    'block scalar': 's: |\n  - [1.0, 2, 3, 4]\n  - [5, 6, 7.5, 8]\nb: 2\n',
    'quoted': 's: "x\n  - [1.0, 2, 3, 4]\n  - [5, 6, 7.5, 8]"\nb: 2\n',
    'plain': 's: text\n  - [1.0, 2, 3, 4]\n  - [5, 6, 7.5, 8]\nb: 2\n',
    'tagged': 'm: !!seq\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n',
    'crlf': 'm:\r\n- [1.0, 2, 3, 4]\r\n- [5, 6, 7.5, 8]\r\nb: 1\r\n',
    'ragged': 'm:\n- [1.0, 2.0, 3.0, 4.0]\n- [5.0, 6.0, 7.5, 8.0, 9.5]\n- [1.0, 2.0, 3.0, 4.0]\n',
    'floats': 'm:\n  - [1.0, 2.0, 3.0, 4.0]\n  - [5.0, -6e3, 7.5, .8]\n  - [1.5, 2., 3.0, 4.0]\n',
    'exponents': 'm:\n- [1e3, 2.0, 3.0, 4.0]\n- [5.0, 6.0, 7.5, 8.0]\n',
    'after': 'm:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n- [5, 6, 7.5, 8]  \n  # c\nb: 1\n',
    'trailing rows': 'm:\n- [1.0, 2, 3, 4]\n- [5, 6, 7.5, 8]\n- [5, 6, 7.5, 8] # x\n'
                     '- [5, 6, 7.5, 8]\n- [5, 6, 7.5, 8]\nb: 2\n',
    'not at a line start': 's: a - [1.0, 2, 3, 4]\n  - [5, 6, 7.5, 8]\n',
}
#: The ones read as one matrix each (the others row by row, or by the general parse).
WHOLE = ('compact', 'deeper', 'top', 'two', 'anchor', 'ragged', 'floats', 'exponents', 'after')


@pytest.mark.parametrize('name', list(MATRICES))
def test_matrices_read_as_before(name):
    text = MATRICES[name]
    fast = yamlio.parse_yaml(text)
    assert repr(fast) == repr(general(text)) == repr(reference(text))
    taken = yamlio._fast_load(text)

    def matrices(value):
        if isinstance(value, yamlio.NumberRows):
            return 1
        if isinstance(value, dict):
            return sum(matrices(v) for v in value.values())
        return sum(matrices(v) for v in value) if isinstance(value, list) else 0

    assert bool(taken is not None and matrices(taken)) == (name in WHOLE)
    if taken is not None:
        # The same numbers, int and float as YAML reads them.
        assert repr(taken) == repr(fast)
        assert _types(taken) == _types(general(text))
    if name in WHOLE:
        # A deep copy copies the rows: changing it leaves the document as it was.
        copied = copy.deepcopy(fast)
        rows = copied if isinstance(copied, list) else copied.get('m') or copied['a']['m']
        rows[0][0] = 99.0
        assert repr(fast) == repr(general(text))


def _types(value):
    """Return the type names of the leaves of ``value`` (nested lists and mappings)."""
    if isinstance(value, dict):
        return {k: _types(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_types(v) for v in value]
    return type(value).__name__


def test_the_parse_pauses_the_collector_and_restores_it():
    import gc
    seen = []
    loader = yamlio.yaml_loader()
    original = loader.construct_document

    def construct(self, node):
        seen.append(gc.isenabled())
        return original(self, node)

    loader.construct_document = construct
    try:
        assert gc.isenabled()
        yamlio.parse_yaml('a: [1.0, 2.0, 3.0, 4.0]\nb: x\n')
        assert gc.isenabled()
        gc.disable()
        try:
            yamlio.parse_yaml('b: x\n')
            assert not gc.isenabled()
        finally:
            gc.enable()
        with pytest.raises(ModelError, match='malformed YAML'):
            yamlio.parse_yaml('a: [1\n')
        assert gc.isenabled()
    finally:
        del loader.construct_document
    assert seen == [False, False]


MAPPING_TEXTS = [
    'a: 1\nb: 2.5\nc: x\nd: "1.0"\ne: !!str 2\nf: !!float 3\ng: 017\nh: 0x1F\ni: 1_000\n',
    'a: yes\nb: null\nc: ~\nd: 2001-12-14\ne: .inf\nf: -.NaN\ng: 1:30\nh: 1e-10\ni: +5\n',
    'base: &b {x: 1, y: 2.0}\nchild:\n  <<: *b\n  y: 3.0\n',
    'a: &s text\nb: *s\nc: &m {k: v}\nd: *m\n',
    '1: one\n2.5: two\nnull: four\ntrue: five\n',
    'a: 1\na: 2\nb: {c: {d: [1.0, 2.0], e: 1.5e3}}\n',
    '=: value key\nb: 1\n',
    'a: !!binary aGVsbG8=\nb: !!set {x, y}\nc: !!omap [{k: 1}, {j: 2}]\n',
    "'quoted key': 1.0\n\"double\": 2\nplain key: [a, b]\n",
]


@pytest.mark.parametrize('text', MAPPING_TEXTS)
def test_mappings_read_as_before(text):
    # Plain string keys take the mapping fast path; merge keys, other keys the general one.
    fast = yamlio.parse_yaml(text)
    assert repr(fast) == repr(reference(text)) and _types(fast) == _types(reference(text))


def test_an_unhashable_key_is_refused_as_before():
    with pytest.raises(ModelError, match='found unhashable key'):
        yamlio.parse_yaml('a: 1\n? [1, 2]\n: x\n')


def test_mapping_aliases_stay_shared():
    doc = yamlio.parse_yaml('a: &m {k: [1.0, 2.0, 3.0, 4.0]}\nb: *m\n')
    assert doc['a'] is doc['b']


WORDS = [
    'a: [Bending, In-Plane Bending, x1]\nb: [1.0, 2, 3, 4]\n',
    'a: [yes, no, on, Off, y, N, null, Null, true]\nb: [1.0, 2, 3, 4]\n',
    'a: [Bending,\n  Twist ing]\nb: [1.0, 2, 3, 4]\n',
    'a: [In-Plane\n  Bending, x]\nb: [1.0, 2, 3, 4]\n',
    'a: [a  b, c]\nb: [1.0, 2, 3, 4]\n',
    'a: [a, b]  # [c, d]\nb: [1.0, 2, 3, 4]\n',
    "a: 'x [a, b] y'\nb: [1.0, 2.0, 3.0, 4.0]\n",
    'a: [x: 1, b]\nb: [1.0, 2.0, 3.0, 4.0]\n',
    'a: [e5, inf, nan, Inf]\nb: [1.0, 2.0, 3.0, 4.0]\n',
    '# [c, d]\na: [c, d]\nb: [1.0, 2.0, 3.0, 4.0]\n',
]


@pytest.mark.parametrize('text', WORDS)
def test_word_lists_read_as_before(text):
    # Mode labels are swapped like numbers; YAML 1.1 booleans and nulls are left to YAML.
    assert repr(yamlio.parse_yaml(text)) == repr(general(text)) == repr(reference(text))


def test_word_lists_take_the_fast_path():
    text = 'a: [Bending, In-Plane Bending]\nb: [1.0, 2, 3, 4]\n'
    swapped = yamlio._numeric_blocks(text)
    assert ['Bending', 'In-Plane Bending'] in swapped[2]
    assert yamlio._fast_load(text) == {'a': ['Bending', 'In-Plane Bending'],
                                       'b': [1.0, 2, 3, 4]}


@pytest.mark.parametrize('text', [
    'a: [1.0, 2.0, 3.0, 4.0, 5.0]\nb: [1.0, 2.0, 3.0, 4.0, 5.0]\n  c: 1\n',
    'a: !!seq [1.0, 2.0, 3.0, 4.0, 5.0]\nb: [1, 2\n',
    'a: [1.0, 2.0, 3.0, 4.0, 5.0]\n b: [1, 2\n',
    'modules: [1.0, 2.0, 3.0, 4.0,\n  5.0]\n\tx: 1\n',
], ids=['indent', 'flow', 'key', 'tab'])
def test_malformed_files_give_the_same_message(text):
    with pytest.raises(ModelError) as fast:
        yamlio.parse_yaml(text, 'm.yaml')
    with pytest.raises(yaml.YAMLError) as slow:
        general(text)
    mark = slow.value.problem_mark
    assert f'line {mark.line + 1}, column {mark.column + 1}' in str(fast.value)
    assert slow.value.problem in str(fast.value)


def big_station():
    """Return model data of 12 modules and 40 appendages of 20 modes (random numbers)."""
    rng = np.random.default_rng(7)
    modules = [{'name': 'M0', 'mass': 5e4, 'center_of_mass': [5.0, 0.0, 0.0],
                'inertia': [4e5, 2e6, 2e6, 0.0, 0.0, 0.0]}]
    for i in range(1, 12):
        modules.append({'name': f'M{i}', 'parent': f'M{i - 1}', 'mass': 4000.0 + i,
                        'center_of_mass': [3.0, 0.0, 0.0], 'inertia': [2e4, 6e4, 6e4, 0, 0, 0],
                        'interface': {'position': [6.0, 0.0, 0.0],
                                      'rpy': [0.1 * i, 0.0, 0.0],
                                      'stiffness': [1e8, 1e8, 2e8, 3e8, 3e8, 1e8]}})
    appendages = []
    for j in range(40):
        mass = 300.0
        frac = rng.dirichlet(np.ones(20)) * 0.5
        part = np.sqrt(frac)[:, None] * np.sqrt([mass] * 3 + [mass * 4] * 3) \
            * rng.choice([-1, 1], (20, 6)) / np.sqrt(6)
        appendages.append({'name': f'A{j}', 'parent': f'M{j % 12}',
                           'mount': {'position': [float(x) for x in rng.uniform(-2, 2, 3)]},
                           'mass': mass, 'center_of_mass': [0.0, 0.0, 0.0],
                           'inertia': [mass * 4] * 3 + [0.0] * 3,
                           'modes': {'frequencies_hz': np.sort(rng.uniform(0.2, 9, 20)).tolist(),
                                     'participation': part.tolist()}})
    return {'name': 'Big', 'modules': modules, 'appendages': appendages}


@pytest.mark.parametrize('style', ['flow', 'block'])
def test_a_big_model_reads_the_same(tmp_path, style):
    data = big_station()
    text = (yamlio.dump(data) if style == 'flow' else
            yaml.safe_dump(data, sort_keys=False, default_flow_style=False))
    path = tmp_path / 'big.yaml'
    path.write_text(text)
    fast = yamlio.load_yaml(path)
    assert fast == reference(text) == data
    station = load_model(path)
    slow = model_from_dict(reference(text), str(path))
    np.testing.assert_array_equal(station.appendages[5].participation,
                                  slow.appendages[5].participation)
    # The raw data copies (numbers lists copy shallowly) and writes back the same text.
    raw = copy.deepcopy(station.raw)
    assert raw == data
    if style == 'flow':
        assert yamlio.dump(raw) == text


def test_element_errors_are_named_as_before():
    data = big_station()
    data['appendages'][3]['modes']['participation'][7][2] = True
    with pytest.raises(ModelError, match=r"participation\[7\]\[2\]': expected a number"):
        model_from_dict(data)
    data = big_station()
    data['appendages'][3]['modes']['frequencies_hz'][11] = -1.0
    with pytest.raises(ModelError, match=r"frequencies_hz\[11\]': must be > 0, got -1"):
        model_from_dict(data)


@pytest.fixture(scope='module')
def skylab_document():
    return solve_modes(load_model(config_file('skylab.yaml'))).to_dict()


def test_streamed_json_is_the_same_text(skylab_document):
    out = io.StringIO()
    write_json(skylab_document, out, chunk=1000)
    assert out.getvalue() == json.dumps(skylab_document, indent=2, allow_nan=False)
    assert json.loads(out.getvalue()) == skylab_document


def test_shares_are_written_as_the_dicts_they_stand_for(skylab_document):
    result = solve_modes(load_model(config_file('skylab.yaml')))
    out = io.StringIO()
    write_json(result.to_dict(shares=Shares), out, chunk=1000)
    assert out.getvalue() == json.dumps(skylab_document, indent=2, allow_nan=False)
    names = ('%r', '100%', 'é"%', 'x')
    values = np.array([1e-300, -0.0, 0.1, 2.0 ** 70])
    for level_doc in ({'a': Shares(names, values)}, [{'b': [Shares(names, values)]}],
                      {'e': Shares((), np.zeros(0))}):
        out = io.StringIO()
        write_json(level_doc, out)
        plain = json.loads(json.dumps(level_doc, default=lambda v: dict(
            zip(v.names, v.values.tolist()))))
        assert out.getvalue() == json.dumps(plain, indent=2)
    with pytest.raises(ValueError, match='not JSON compliant'):
        write_json({'a': Shares(names, np.array([0.0, np.nan, 1.0, 2.0]))}, io.StringIO())
    with pytest.raises(ValueError, match='4 names for 3 values'):
        write_json({'a': Shares(names, values[:3])}, io.StringIO())


def _many_shares(rows=40, width=500, bad=None):
    rng = np.random.default_rng(11)
    names = tuple(f'C{i}%' for i in range(width))
    doc = {'modes': [{'mode': k, 'kinetic_energy': Shares(names, rng.random(width) ** 9),
                      'strain_energy': Shares(names, rng.random(width))}
                     for k in range(rows)], 'tail': [1.5]}
    if bad is not None:
        doc['modes'][bad]['strain_energy'].values[7] = np.inf
    plain = json.loads(json.dumps(doc, default=lambda v: dict(zip(v.names, v.values.tolist()))))
    return doc, plain


def test_a_big_document_is_encoded_by_two_processes_as_by_one(monkeypatch):
    from discus_ros.core.modes import json_text
    monkeypatch.setattr(json_text, 'PARALLEL_SHARES', 1000)
    doc, plain = _many_shares()
    started = []
    real_start = json_text._Elsewhere.start

    def start(document, workers):
        helper = real_start(document, workers)
        started.append(helper.process is not None)
        return helper
    monkeypatch.setattr(json_text._Elsewhere, 'start', staticmethod(start))
    texts = {}
    for workers in (1, 2):
        out = io.StringIO()
        write_json(doc, out, chunk=5000, workers=workers)
        texts[workers] = out.getvalue()
    assert started == [False, True]
    assert texts[1] == texts[2] == json.dumps(plain, indent=2)
    # Below the threshold, one process.
    monkeypatch.setattr(json_text, 'PARALLEL_SHARES', 40 * 2 * 500)
    write_json(doc, io.StringIO(), workers=2)
    assert started[-1] is False


@pytest.mark.parametrize('bad', [3, 35])
def test_a_non_finite_share_raises_in_either_half(monkeypatch, bad):
    from discus_ros.core.modes import json_text
    monkeypatch.setattr(json_text, 'PARALLEL_SHARES', 1000)
    doc, _ = _many_shares(bad=bad)
    with pytest.raises(ValueError, match='not JSON compliant'):
        write_json(doc, io.StringIO(), workers=2)


def test_rows_of_a_second_process_that_died_are_encoded_here(monkeypatch):
    from discus_ros.core.modes import json_text
    monkeypatch.setattr(json_text, 'PARALLEL_SHARES', 1000)
    doc, plain = _many_shares()
    helper = json_text._Elsewhere.start(doc, 2)
    helper.process.kill()
    helper.process.wait()
    out = io.StringIO()
    for piece in json_text._encode(doc, 0, helper):
        out.write(piece)
    helper.close()
    assert out.getvalue() == json.dumps(plain, indent=2)


def test_dominant_shares_are_the_group_sums_of_the_energy_split():
    result = solve_modes(load_model(config_file('skylab.yaml')))
    components = result.system.components
    for d in result.descriptions():
        group = [c.name for c in components if c.group == d.dominant]
        assert d.kinetic_share == pytest.approx(sum(d.kinetic_energy[c] for c in group),
                                                rel=1e-12)
        assert d.strain_share == pytest.approx(sum(d.strain_energy[c] for c in group),
                                               rel=1e-12)
        assert sum(d.kinetic_energy.values()) == pytest.approx(1.0, rel=1e-12)
        assert d.kinetic_energy is d.kinetic_energy       # made once


def test_streamed_json_of_odd_values():
    odd = {'a': [], 'b': {}, 'c': [1, 2.5, True, None, 'é"\n'], 'd': {'x': 1.0, 'y': -0.0},
           'e': [[1.0], {'k': [{}]}], 'f': (1, 2),
           'g': {'%r': 1e-300, '100%': 5e+300, '%%s': 0.1, 'é"%': 1.0, 'x': 2.0 ** 70},
           'h': [{'%': 1.5}, {'%': 2.5}]}
    out = io.StringIO()
    write_json(odd, out)
    assert out.getvalue() == json.dumps(odd, indent=2, allow_nan=False)
    for bad in ({'x': float('nan')}, {'x': [float('inf')]}, {'x': {'y': -float('inf')}}):
        with pytest.raises(ValueError, match='not JSON compliant'):
            write_json(bad, io.StringIO())
