#!/usr/bin/env python3
"""
Write the generated parts of docs/skylab.md and README.md from config/skylab.yaml.

Run from anywhere: ``python tools/skylab_report.py`` (tools/build_skylab.py runs it
after the calibration). The text between ``<!-- BEGIN GENERATED: name -->`` and
``<!-- END GENERATED: name -->`` is replaced; everything else is left alone. The
paper's tables come from config/skylab_paper.yaml (discus_ros.core.calibration.skylab_paper),
as for tools/build_skylab.py and test/core/calibration/test_skylab.py.
"""

import argparse
import os
import re
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def paper(root):
    """Return the paper's Skylab data, read from ``root``'s config/skylab_paper.yaml."""
    from discus_ros.core.calibration import load_paper
    return load_paper(os.path.join(root, 'config', 'skylab_paper.yaml'))


def comparison(root):
    """Return the comparison rows (ComparisonRow) and the modal result of the model."""
    from discus_ros.core.model import load_model
    from discus_ros.core.modes import solve_modes
    from discus_ros.core.calibration import compare_table2
    station = load_model(os.path.join(root, 'config', 'skylab.yaml'))
    table2 = paper(root).table2
    result = solve_modes(station, count=len(table2))
    return compare_table2(result, paper(root)), result


def table_markdown(rows):
    """Return the side-by-side table as Markdown."""
    out = ['| Mode | Paper (Hz) | Ours (Hz) | Diff. (%) | Paper description | Ours |',
           '|---:|---:|---:|---:|---|---|']
    for mode, fp, fo, diff, dp, do, same in rows:
        mark = '' if same else ' **(differs)**'
        flag = ' **' if abs(diff) > 3.0 else ''
        out.append(f'| {mode} | {fp:.3f} | {fo:.3f} | {flag}{diff:+.1f}{flag.strip()} | {dp} | '
                   f'{do}{mark} |')
    return '\n'.join(out)


def summary_markdown(rows):
    """Return the summary bullet list of the comparison."""
    from discus_ros.core.calibration import summarise, WITHIN_PERCENT
    stats = summarise(rows)
    diffs = [r.difference_percent for r in rows]
    largest = max(range(len(rows)), key=lambda k: abs(diffs[k]))
    groups = {}
    for r in rows:
        groups.setdefault(r.paper_description, [0, 0])[0] += 1
    for r in rows:
        if r.same_description:
            groups[r.paper_description][1] += 1
    outside = [r for r in rows if abs(r.difference_percent) > WITHIN_PERCENT]
    lines = [f"- Descriptions: {stats.same_description} of {stats.count} modes carry the "
             "paper's description (a paper description that names only a group, mode 52 "
             '"Canister", matches any mode of that group).',
             f'- Frequencies: RMS difference {stats.rms_percent:.2f} %, largest '
             f'{diffs[largest]:+.2f} % (mode {rows[largest].mode}); {stats.within} of '
             f'{stats.count} modes within {WITHIN_PERCENT:g} %.']
    if outside:
        listed = ', '.join(f'mode {r.mode} ({r.difference_percent:+.1f} %)' for r in outside)
        lines.append(f'- Outside {WITHIN_PERCENT:g} %: {listed}.')
    lines.append('- Modes per paper description (paper / ours with that description): ' +
                 '; '.join(f'{k} {v[0]}/{v[1]}' for k, v in groups.items()) + '.')
    return '\n'.join(lines)


def modes_head(result, n=12):
    """Return the first rows of the ``discus modes`` table."""
    from discus_ros.commands.modes import format_table
    text = format_table(result).splitlines()
    return '\n'.join(text[:4 + n])


def model_facts(root):
    """Return a Markdown table of derived mass properties (Table 1, converted)."""
    out = ['| Component | Mass (kg) | Ixx | Iyy | Izz (kgf m s^2, Table 1) | Ixx | Iyy | Izz '
           '(kg m^2) |', '|---|---:|---:|---:|---:|---:|---:|---:|']
    for key, row in paper(root).table1.items():
        ixx, iyy, izz = row.inertia
        sx, sy, sz = row.inertia_si
        out.append(f'| {key} | {row.mass:,.0f} | {ixx:,.0f} | {iyy:,.0f} | {izz:,.0f} | '
                   f'{sx:,.0f} | {sy:,.0f} | {sz:,.0f} |')
    return '\n'.join(out)


def checks_markdown(root):
    """Return the numerical checks quoted in the discussion of docs/skylab.md."""
    import scipy.linalg as sla
    from discus_ros.core.modes import assemble
    from discus_ros.core.model import load_model
    station = load_model(os.path.join(root, 'config', 'skylab.yaml'))
    system = assemble(station)
    m = system.mass.toarray()
    k = system.stiffness.toarray()
    held = np.sqrt(np.maximum(sla.eigh(k[6:, 6:], m[6:, 6:], eigvals_only=True), 0)) / (
        2 * np.pi)
    free = np.sqrt(np.maximum(sla.eigh(k, m, eigvals_only=True), 0))[6:] / (2 * np.pi)
    ows = station.component('OWS_SA_1')
    atm = [a for a in station.appendages if a.group == 'ATM Solar Array']
    lowest_ows = float(np.min(ows.frequencies_hz))
    n_below = int(np.sum(held < lowest_ows - 1e-9))
    # Reactions of the four wings' highest retained mode (second twisting) on the ATM.
    reactions = np.array([a.participation[-1] @ system.mount_transform[
        system.component_names.index(a.name) - system.n_modules] for a in atm])
    sv = np.linalg.svd(reactions, compute_uv=False)
    rank = int(np.sum(sv > 1e-8 * sv[0]))
    n_ows_le = int(np.sum(np.concatenate([a.frequencies_hz for a in station.appendages
                                          if a.group == 'OWS Solar Array']) <= 4.811))
    lines = [
        f'- With the OWS/AM/MDA held fixed, the model has {n_below} modes below the lowest OWS '
        f'array cantilever frequency {lowest_ows:.3f} Hz (held modes 1-6: '
        + ', '.join(f'{f:.3f}' for f in held[:6]) + " Hz); the free station's elastic modes "
        f'5 and 6 are {free[4]:.3f} and {free[5]:.3f} Hz.',
        f"- Rank of the four ATM wings' second-twisting reactions on the ATM: {rank} (of 4), "
        f'so at least {4 - rank} combination(s) of the four modes leave the ATM at rest and '
        'stay exactly at the cantilever frequency.',
        f'- OWS array cantilever modes at or below 4.811 Hz in the model: {n_ows_le} of 48 '
        '(Table 2 shows 32 OWS array modes up to 4.811 Hz).',
    ]
    return '\n'.join(lines)


def replace_block(text, name, body, where='docs/skylab.md'):
    """Replace the generated block ``name`` in ``text`` (of file ``where``)."""
    pattern = re.compile(rf'(<!-- BEGIN GENERATED: {name} -->\n).*?(<!-- END GENERATED: '
                         rf'{name} -->)', re.S)
    if not pattern.search(text):
        raise SystemExit(f'{where}: no generated block {name!r}')
    return pattern.sub(lambda m: m.group(1) + body + '\n' + m.group(2), text)


def rewrite(path, blocks):
    """Replace the generated blocks ``{name: body}`` of file ``path``."""
    with open(path) as handle:
        text = handle.read()
    for name, body in blocks.items():
        text = replace_block(text, name, body, os.path.relpath(path))
    with open(path, 'w') as handle:
        handle.write(text)


def write_report(root=ROOT):
    """Rewrite the generated blocks of docs/skylab.md and README.md."""
    rows, result = comparison(root)
    table = table_markdown(rows)
    rewrite(os.path.join(root, 'docs', 'skylab.md'), {
        'table': table,
        'summary': summary_markdown(rows),
        'modes': '```\n$ discus modes\n' + modes_head(result) + '\n...\n```',
        'masses': model_facts(root),
        'checks': checks_markdown(root),
    })
    rewrite(os.path.join(root, 'README.md'), {'table': table})
    print(summary_markdown(rows))


def main(argv=None):
    """Parse the (empty) command line and write the report."""
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n\n')[0])
    parser.parse_args(argv)
    write_report()
    return 0


if __name__ == '__main__':
    sys.exit(main())
