r"""
``discus campaign report`` as a user runs it (the command in a subprocess).

A grid campaign of the example station (one wing's twisting dispersed) run with ``--serial``,
then ``discus campaign --resume`` of a table as an earlier version wrote it, then the report:

* every file it writes is named on a "wrote" line and none has ``=`` (the grid point
  ``speed=0.02`` becomes ``speed_0.02``), no column of the table has ``/``;
* the tracked modes are named after the nominal ones, the sample count the P99.73/90
  order-statistics bound needs is the closed form's (852: the smallest N with
  :math:`1 - 0.9973^N \ge 0.90`) and the normal tolerance factor of 4 samples is the noncentral
  *t* one written out here (:math:`t'_{0.90}(3, z_{0.9973}\sqrt{4})/\sqrt{4}`, scipy);
* a table whose header has the old names (``/``) resumes and reports.
"""

import csv
import math
import os
import subprocess
import sys

from discus_ros.core.inputs import dump
from repo_paths import EXAMPLE, ROOT
from scipy.stats import nct, norm


def discus(*args):
    return subprocess.run([sys.executable, '-m', 'discus_ros.cli', *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


def write_campaign(folder):
    (folder / 'station.yaml').write_text(open(EXAMPLE).read())
    (folder / 'camp.yaml').write_text(dump({
        'model': 'station.yaml', 'seed': 5, 'samples': 4, 'duration': 0.5, 'dt': 0.01,
        'dispersions': [{'parameter': 'frequency:WingA:3', 'distribution': 'uniform',
                         'low': 0.9, 'high': 1.1}],
        'cases': [{'name': 'push', 'grid': {'speed': [0.02]},
                   'events': [{'time': 0.1, 'wrench': {'frame': 'WingA/tip',
                                                       'value': [0, 0, '${speed}', 0, 0, 0],
                                                       'until': 0.2}}]}],
        'record': {'frequencies': 6, 'pose_deflections': ['WingA/tip']}}))
    return folder / 'camp.yaml'


def test_report_names_bounds_and_files(tmp_path):
    spec = write_campaign(tmp_path)
    out = tmp_path / 'out'
    proc = discus('campaign', spec, '-o', out, '--serial', '--quiet')
    assert proc.returncode == 0, proc.stderr
    with open(out / 'runs.csv', newline='') as handle:
        header = next(csv.reader(handle))
    assert 'deflection_WingA.tip_m' in header and not [c for c in header if '/' in c]
    proc = discus('campaign', 'report', out)
    assert proc.returncode == 0, proc.stderr
    written = [line.split(' ', 1)[1] for line in proc.stdout.splitlines()
               if line.startswith('wrote ')]
    names = sorted(os.path.basename(p) for p in written)
    assert names == ['envelope_push_speed_0.02.png', 'frequencies.png', 'report.md',
                     'sensitivity_push_speed_0.02.png']
    assert all(os.path.exists(p) for p in written)
    text = (out / 'report.md').read_text()
    need = next(n for n in range(1, 10 ** 4) if 1 - 0.9973 ** n >= 0.90)
    assert need == 852 and f'it needs at least {need} samples' in text
    k = nct.ppf(0.90, 3, norm.ppf(0.9973) * 2.0) / 2.0
    assert f'({k:.3f}) |' in text
    assert '| mode 5 Solar Wing Twisting (2.2 Hz) | 4 |' in text


def test_a_table_with_the_old_column_names_resumes(tmp_path):
    spec = write_campaign(tmp_path)
    out = tmp_path / 'out'
    proc = discus('campaign', spec, '-o', out, '--serial', '--quiet', '--limit', '2')
    assert proc.returncode == 0, proc.stderr
    path = out / 'runs.csv'
    lines = path.read_text().splitlines()
    old = lines[0].replace('deflection_WingA.tip_m', 'deflection_WingA/tip_m').replace(
        'rotation_WingA.tip_rad', 'rotation_WingA/tip_rad')
    assert old != lines[0]
    path.write_text('\n'.join([old] + lines[1:]) + '\n')
    proc = discus('campaign', spec, '-o', out, '--serial', '--quiet', '--resume')
    assert proc.returncode == 0, proc.stderr
    with open(path, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4 and all(math.isfinite(float(r['deflection_WingA.tip_m']))
                                  for r in rows)
    proc = discus('campaign', 'report', out)
    assert proc.returncode == 0, proc.stderr
