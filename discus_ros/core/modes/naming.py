r"""
Energy-based identification of elastic modes (the paper's naming).

strain energy in each component are computed; the dominant *group* is the one
holding the largest share of the total vibration energy (kinetic plus strain);
its dominant motion is the label of the cantilever mode holding most of the
group's strain energy (appendages) or the relative DOF holding most of the
interface strain energy (rigid modules: ``X-Translation``, ``Y-Translation``,
``Z-Translation``, ``Twisting`` about the module's longitudinal axis,
``Rotation`` about the others).
"""

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..frames import inertia_about_com

_TRANSLATION_LABELS = ('X-Translation', 'Y-Translation', 'Z-Translation')


@dataclass(frozen=True, eq=False)
class EnergyTable:
    """
    The energy split of every mode over every component, shared by a result's descriptions.

    ``names`` (c,) are the components in coordinate order; ``kinetic`` and ``strain``
    (k, c) the fractions of each mode's kinetic and strain energy (a row sums to 1, or is
    all zero when the mode has none).
    """

    names: tuple
    kinetic: np.ndarray
    strain: np.ndarray


@dataclass(frozen=True)
class ModeDescription:
    """
    Energy split and name of one elastic mode.

    ``kinetic_energy`` and ``strain_energy`` (component -> fraction, each summing to 1) are
    made on first use from the result's :class:`EnergyTable` (``table``, row ``mode - 1``):
    a station of 30,000 appendages has 200 modes x 31,000 shares of each.
    """

    mode: int                 # elastic mode number, from 1
    frequency_hz: float
    description: str
    dominant: str             # dominant group
    kinetic_share: float      # share of the kinetic energy in the dominant group
    strain_share: float       # share of the strain energy in the dominant group
    table: EnergyTable = field(repr=False, compare=False)

    @cached_property
    def kinetic_energy(self):
        """Return component -> fraction of the kinetic energy (sums to 1)."""
        return dict(zip(self.table.names, self.table.kinetic[self.mode - 1].tolist()))

    @cached_property
    def strain_energy(self):
        """Return component -> fraction of the strain energy (sums to 1)."""
        return dict(zip(self.table.names, self.table.strain[self.mode - 1].tolist()))


def _rigid_labels(module, weights):
    """Sum per-DOF energies ``weights`` (6,) of a rigid module into motion labels."""
    axis = module.longitudinal_axis
    out = dict(zip(_TRANSLATION_LABELS, weights[:3]))
    for d in range(3):
        label = 'Twisting' if axis == d else 'Rotation'
        out[label] = out.get(label, 0.0) + weights[3 + d]
    return out


def label_weights(system):
    """
    Return the strain-energy label map of :func:`describe_modes`.

    ``(weights, groups, names)``: ``weights`` (pairs x n, sparse) gives, applied to the
    squared shapes, the strain energy of each (group, label) pair; the pairs are ordered by
    group, and within a group by first appearance over the components in coordinate order
    (the order in which the paper-style naming meets them, which settles ties); ``groups``
    (n_groups + 1) are the pair offsets of each group, ``names`` the labels.
    """
    st = system.station
    rows, cols, vals, names, bounds = [], [], [], [], [0]
    members = {group: [] for group in system.groups}
    for info in system.components:
        members[info.group].append(info)
    for group in system.groups:
        index = {}
        for info in members[group]:
            if info.kind == 'appendage':
                a = st.appendages[info.index]
                dofs = np.arange(info.dofs.start, info.dofs.stop)
                labels = a.labels
                weight = system.modal_stiffness[info.index]
            elif info.index > 0:
                m = st.modules[info.index]
                dofs = np.arange(6 * info.index, 6 * info.index + 6)
                labels = list(_TRANSLATION_LABELS) + [
                    'Twisting' if m.longitudinal_axis == d else 'Rotation' for d in range(3)]
                weight = np.diag(m.interface.stiffness)
            else:
                continue
            for lab in labels:
                if lab not in index:
                    index[lab] = len(names) + len(index)
            rows.append([index[lab] for lab in labels])
            cols.append(dofs)
            vals.append(weight)
        names += sorted(index, key=index.get)
        bounds.append(len(names))
    if rows:
        weights = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))),
                                shape=(len(names), system.dof))
    else:
        weights = sp.csr_matrix((0, system.dof))
    return weights, np.array(bounds), names


def describe_modes(system, frequencies_hz, shapes):
    """
    Name each mode by where its energy lies (the paper's method).

    Returns a list of :class:`ModeDescription`, one per column of ``shapes``.
    """
    st = system.station
    kin, strain = system.component_energies(shapes)
    kin = np.maximum(kin, 0.0)
    strain = np.maximum(strain, 0.0)
    ksum = kin.sum(axis=0)
    ssum = strain.sum(axis=0)
    ksum[ksum == 0] = 1.0
    ssum[ssum == 0] = 1.0
    kfrac = kin / ksum
    sfrac = strain / ssum
    table = EnergyTable(tuple(system.component_names), np.ascontiguousarray(kfrac.T),
                        np.ascontiguousarray(sfrac.T))
    group_index = {group: g for g, group in enumerate(system.groups)}
    group_of = np.array([group_index[c.group] for c in system.components])
    n_groups = len(system.groups)
    motion = system.module_motion(shapes)
    # Strain energy of every (group, label) pair in every mode, in one product.
    weights, bounds, label_names = label_weights(system)
    # (In blocks of columns: the squares of all the shapes of a big station at once would
    # be one more array of their size.)
    energy = np.empty((weights.shape[0], shapes.shape[1]))
    step = max(1, (1 << 22) // max(1, shapes.shape[0]))
    for s in range(0, shapes.shape[1], step):
        block = shapes[:, s:s + step]
        energy[:, s:s + step] = weights @ (block * block)
    energy /= ssum
    score = np.zeros((n_groups, shapes.shape[1]))
    np.add.at(score, group_of, kfrac + sfrac)
    dominant = np.argmax(score, axis=0)
    kin_groups = np.zeros_like(score)
    strain_groups = np.zeros_like(score)
    np.add.at(kin_groups, group_of, kfrac)
    np.add.at(strain_groups, group_of, sfrac)

    out = []
    for k in range(shapes.shape[1]):
        g = int(dominant[k])
        part = energy[bounds[g]:bounds[g + 1], k]
        if part.sum() < 1e-9 and group_of[0] == g:
            # Only the primary (no interface) moves: name its motion by kinetic energy at its
            # centre of mass.
            m = st.modules[0]
            v = motion[0, :, k]
            vc = v[:3] + np.cross(v[3:], m.center_of_mass)
            ic = inertia_about_com(m.mass, m.center_of_mass, m.inertia)
            w = np.concatenate([m.mass * vc ** 2, np.diag(ic) * v[3:] ** 2])
            labels = _rigid_labels(m, w)
            label = max(labels, key=labels.get)
        elif part.size:
            label = label_names[bounds[g] + int(np.argmax(part))]
        else:
            label = ''
        group = system.groups[g]
        description = f'{group} {label}'.strip()
        out.append(ModeDescription(
            mode=k + 1, frequency_hz=float(frequencies_hz[k]), description=description,
            dominant=group, kinetic_share=float(kin_groups[g, k]),
            strain_share=float(strain_groups[g, k]), table=table))
    return out
