r"""
Campaign files written for the tests: two bodies on an axial spring, and the table read back.

``spring_pair`` writes a body A and a body B joined by an axial spring ``K`` through both
centres of mass (stiff otherwise): its axial mode has the reduced mass ``MU`` and the
frequency :math:`\sqrt{K/\mu}/2\pi`. ``write`` writes data (YAML) or text to a path,
``table`` reads a campaign's CSV table as dictionaries.
"""

import csv

from discus_ros.core.inputs import dump

M1, M2 = 2000.0, 500.0                  # kg
K = 4.0e4                               # N/m, axial
MU = M1 * M2 / (M1 + M2)


def write(path, data):
    """Write ``data`` (YAML of a mapping, or text) to ``path``; return it as a string."""
    path.write_text(dump(data) if not isinstance(data, str) else data)
    return str(path)


def spring_pair(tmp_path):
    """Write two bodies on an axial spring K through both centres of mass (stiff otherwise)."""
    return write(tmp_path / 'pair.yaml', {
        'name': 'spring pair',
        'modules': [{'name': 'A', 'mass': M1, 'center_of_mass': [0.0, 0.0, 0.0],
                     'inertia': [800.0, 900.0, 900.0, 0, 0, 0]},
                    {'name': 'B', 'parent': 'A', 'mass': M2, 'center_of_mass': [1.5, 0, 0],
                     'inertia': [100.0, 1500.0, 1500.0, 0, 0, 0],
                     'interface': {'position': [3.0, 0.0, 0.0],
                                   'stiffness': [K, 4e7, 4e7, 4e8, 4e8, 4e8]}}]})


def table(path):
    """Return the rows of a campaign CSV file as dictionaries."""
    with open(path, newline='') as handle:
        rows = list(csv.DictReader(handle))
    return rows
