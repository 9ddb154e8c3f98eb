r"""
The Skylab data of the DISCUS paper (Tables 1 and 2), and the comparison with Table 2.

``config/skylab_paper.yaml`` holds, typed once as printed, what the paper
("Natural frequencies of an orbiting space station") publishes about Skylab:

* Table 1: per object, its mass (kg) and moments of inertia
  :math:`I_{xx}, I_{yy}, I_{zz}` about the interface with its supporting module,
  in kg-sec^2-m, i.e. kgf m s^2: :math:`I\,[\mathrm{kg\,m^2}] = g_0\,I\,[\mathrm{kgf\,m\,s^2}]`
  with :math:`g_0` = :data:`G0`;
* the cantilever frequency ranges of the flexible modules (Hz);
* Table 2: the 65 lowest elastic modes, number, frequency (Hz) and description.

:func:`load_paper` reads it (``yaml.safe_load``). The reconstruction
(tools/build_skylab.py), the report (tools/skylab_report.py) and the tests read
the tables from here.

Comparison. For the modes of a :class:`~discus_ros.core.modes.ModalResult`
paired in order with Table 2's (mode *n* with mode *n*), the relative frequency
difference is :math:`\delta_n = f_n / f_n^{paper} - 1`; the summary figures are
the RMS difference :math:`\sqrt{\frac{1}{N}\sum_n \delta_n^2}`, the number of
modes with :math:`|\delta_n| \le 3\,\%` and the number whose paper description
equals ours, or our dominant group (so that a paper description naming only a
group, mode 52 "Canister", matches any mode of that group).
"""

from dataclasses import dataclass
import functools
import math
from types import MappingProxyType
from typing import NamedTuple

from ..errors import InputError, ModelError
from ..inputs import config_file

#: File of the paper's data, in the package's config directory.
PAPER_FILE = 'skylab_paper.yaml'
#: Standard gravity (m/s^2): Table 1's kgf m s^2 times G0 is kg m^2.
G0 = 9.80665
#: A mode is "within" the paper's frequency when :math:`|\delta| \le` this (per cent).
WITHIN_PERCENT = 3.0


@dataclass(frozen=True)
class Table1Row:
    """
    One object of Table 1.

    Attributes
    ----------
    key : str
        Name used by the reconstruction (``OWS``, ``ATM_SA``, ...).
    object_name : str
        The paper's name of the object.
    count : int
        How many of them the station has (typical arrays: 4 ATM, 2 OWS).
    mass : float
        Mass (kg).
    inertia : tuple of float
        :math:`I_{xx}, I_{yy}, I_{zz}` about the interface, as printed (kgf m s^2).

    """

    key: str
    object_name: str
    count: int
    mass: float
    inertia: tuple

    @property
    def inertia_si(self):
        """Return the moments of inertia in kg m^2 (``G0`` times the printed values)."""
        return tuple(i * G0 for i in self.inertia)


@dataclass(frozen=True)
class Table2Row:
    """One mode of Table 2: number (from 1), frequency (Hz) and description."""

    mode: int
    frequency_hz: float
    description: str


@dataclass(frozen=True)
class SkylabPaper:
    """
    The paper's Skylab data.

    Attributes
    ----------
    table1 : mapping
        Key -> :class:`Table1Row`, in the paper's order (read-only).
    cantilever_ranges_hz : mapping
        Flexible module group -> (lowest, highest) cantilever frequency (Hz).
    table2 : tuple of Table2Row
        Modes 1 to 65, in order.

    """

    table1: dict
    cantilever_ranges_hz: dict
    table2: tuple


class ComparisonRow(NamedTuple):
    """One mode of ours beside the paper's (a tuple, in this field order)."""

    mode: int
    paper_hz: float
    ours_hz: float
    difference_percent: float
    paper_description: str
    our_description: str
    same_description: bool


class ComparisonSummary(NamedTuple):
    """Summary figures of a comparison (see the module docstring)."""

    rms_percent: float
    within: int
    same_description: int
    count: int


@functools.lru_cache(maxsize=4)
def load_paper(path=None):
    """
    Return the paper's Skylab data.

    Parameters
    ----------
    path : str or Path, optional
        The data file; default :data:`PAPER_FILE` in the package's config
        directory (:func:`~discus_ros.core.inputs.resources.config_file`).

    Returns
    -------
    SkylabPaper

    Raises
    ------
    ModelError
        The file does not hold the expected tables.

    """
    from ..inputs import load_yaml
    path = config_file(PAPER_FILE) if path is None else path
    data = load_yaml(path, 'paper tables')

    def fail(message, field=None):
        return ModelError(message, str(path), None, field)

    if not isinstance(data, dict) or data.get('format_version') != 1:
        raise fail('expected a mapping with format_version 1')
    try:
        table1 = {}
        for k, row in enumerate(data['table1']):
            inertia = tuple(float(v) for v in row['inertia_kgf_m_s2'])
            if len(inertia) != 3:
                raise fail('expected 3 moments of inertia', f'table1[{k}].inertia_kgf_m_s2')
            table1[row['key']] = Table1Row(str(row['key']), str(row['object']),
                                           int(row['count']), float(row['mass_kg']), inertia)
        ranges = {str(name): (float(lo), float(hi))
                  for name, (lo, hi) in data['cantilever_ranges_hz'].items()}
        table2 = tuple(Table2Row(int(row['mode']), float(row['frequency_hz']),
                                 str(row['description'])) for row in data['table2'])
    except (KeyError, TypeError, ValueError) as exc:
        raise fail(f'malformed tables ({type(exc).__name__}: {exc})') from None
    if [r.mode for r in table2] != list(range(1, len(table2) + 1)):
        raise fail('modes must be numbered 1, 2, ... in order', 'table2')
    return SkylabPaper(MappingProxyType(table1), MappingProxyType(ranges), table2)


def compare_table2(result, paper=None):
    r"""
    Return our modes beside Table 2's, mode by mode.

    Parameters
    ----------
    result : ModalResult
        Modes of the Skylab model, at least as many as Table 2 has.
    paper : SkylabPaper, optional
        Default :func:`load_paper`.

    Returns
    -------
    list of ComparisonRow
        One per Table 2 mode; ``difference_percent`` is :math:`100\,\delta_n`.

    """
    paper = load_paper() if paper is None else paper
    ours = result.descriptions()
    if len(ours) < len(paper.table2):
        raise InputError(f'{len(ours)} modes given, Table 2 has {len(paper.table2)}')
    rows = []
    for row, d in zip(paper.table2, ours):
        rows.append(ComparisonRow(
            row.mode, row.frequency_hz, d.frequency_hz,
            100.0 * (d.frequency_hz / row.frequency_hz - 1.0), row.description,
            d.description, row.description in (d.description, d.dominant)))
    return rows


def summarise(rows):
    """Return the :class:`ComparisonSummary` of comparison rows."""
    diffs = [r.difference_percent for r in rows]
    return ComparisonSummary(
        math.sqrt(sum(d * d for d in diffs) / len(diffs)),
        sum(1 for d in diffs if abs(d) <= WITHIN_PERCENT),
        sum(1 for r in rows if r.same_description), len(rows))
