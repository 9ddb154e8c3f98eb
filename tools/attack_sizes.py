#!/usr/bin/env python3
"""
Try classes of oversized, lying and special-file inputs against the ``discus`` command line.

Each attack runs ``python -m discus_ros.cli ...`` in a fresh process under an address-space
limit (``--limit-gb``, default 12, so that a runaway allocation fails instead of swapping
the machine) and a timeout; it *holds* when the process does what is expected -- exit status
2 with exactly one stderr line and no traceback for a refusal, exit status 0 for an input
that is legitimate -- within the timeout and under its peak-memory budget (its resident set,
from ``wait4``). The surfaces: FE readers (sizes, complex matrices), simulate and scenario
sizes, campaigns and ``--resume``, bags and replay, plant and bode, the re-synthesis worker.

``python tools/attack_sizes.py [--surface NAME] [--domain-id N]`` prints one line per attack
and the tried/held counts per surface (docs/robustness.md records them). The replay attacks
that start rclpy use ``--domain-id`` (default: ``DISCUS_TEST_DOMAIN_ID``, else 140).
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile

from attack_harness import Attacks, Outcome, ROOT

sys.path.insert(0, ROOT)
EXAMPLE = os.path.join(ROOT, 'config', 'example_station.yaml')
FE = os.path.join(ROOT, 'docs', 'fe-example')
BOOM = ['--mass', os.path.join(FE, 'boom_M.mtx'), '--stiffness', os.path.join(FE, 'boom_K.mtx'),
        '--grids', os.path.join(FE, 'boom_grids.csv'), '--boundary', '1', '--units', 'mm-kg-s',
        '--name', 'boom', '--parent', 'hub']
BANNER = '%%MatrixMarket matrix coordinate real symmetric\n'


# ----------------------------------------------------------------------------- surfaces

def fe_attacks(a):
    """FE readers: sizes from headers, complex matrices, grid tables, option values."""
    import numpy as np
    s = 'fe'
    mtx = {
        'mtx 1e9 x 1e9, 1 entry': '1000000000 1000000000 1\n1 1 1.0\n',
        'mtx 1e9 x 1e9, 1e9 entries': '1000000000 1000000000 1000000000\n1 1 1.0\n',
        'mtx 1e5 x 1e5, 1e9 entries': '100000 100000 1000000000\n1 1 1.0\n',
        'mtx entries > n^2': '3 3 10\n1 1 1.0\n',
        'mtx not square': '3 4 1\n1 1 1.0\n',
        'mtx size -1': '-1 -1 1\n',
        'mtx size text': 'a b c\n',
        'mtx size 5000 digits': '9' * 5000 + ' 1 1\n',
        'mtx size 1e9 (float)': '1e9 1e9 1\n',
        'mtx no size line': '% nothing\n',
    }
    for name, body in mtx.items():
        path = a.write('bad.mtx', BANNER + body)
        a.attack(s, name, ['import', 'matrices', *BOOM, '--mass', path], rss_mb=600)
    for name, banner in {'mtx field complex': 'coordinate complex general',
                         'mtx symmetry hermitian': 'coordinate real hermitian',
                         'mtx array complex': 'array complex general',
                         'mtx field COMPLEX': 'coordinate COMPLEX symmetric'}.items():
        path = a.write('c.mtx', f'%%MatrixMarket matrix {banner}\n2 2 2\n1 1 1.0 0.5\n'
                                '2 2 1.0 0.0\n')
        for command in ('import', 'check'):
            argv = [command, 'matrices', *BOOM[:10], '--stiffness', path]
            if command == 'import':
                argv += BOOM[10:]
            a.attack(s, f'{name} ({command})', argv, pattern='is complex', rss_mb=600)
    path = a.write('arr.mtx', '%%MatrixMarket matrix array real general\n100000 100000\n1\n')
    a.attack(s, 'mtx array 1e5 x 1e5', ['import', 'matrices', *BOOM, '--mass', path])
    # .npz: a compressed bomb (the issue's: 3 MB to 3.2 GB), lying headers, complex arrays.
    bomb = a.path('bomb.npz')
    with zipfile.ZipFile(bomb, 'w', zipfile.ZIP_DEFLATED) as archive:
        from numpy.lib import format as npy
        with archive.open('M.npy', 'w', force_zip64=True) as member:
            npy.write_array_header_1_0(member, {'descr': '<f8', 'fortran_order': False,
                                                'shape': (20000, 20000)})
            zeros, left = bytes(2 ** 24), 20000 * 20000 * 8
            while left:
                member.write(zeros[:min(left, len(zeros))])
                left -= min(left, len(zeros))
    a.attack(s, f'npz bomb ({os.path.getsize(bomb) // 2 ** 20} MB -> 3.2 GB)',
             ['import', 'matrices', *BOOM, '--mass', bomb], rss_mb=600,
             pattern='is 20000 x 20000|grids give|needs about')
    import io
    from numpy.lib import format as npy

    def npz(name, members):
        path = a.path(name)
        with zipfile.ZipFile(path, 'w', zipfile.ZIP_DEFLATED) as archive:
            for key, value in members.items():
                if isinstance(value, bytes):
                    archive.writestr(key + '.npy', value)
                else:
                    buf = io.BytesIO()
                    np.save(buf, value)
                    archive.writestr(key + '.npy', buf.getvalue())
        return path

    header = io.BytesIO()
    npy.write_array_header_1_0(header, {'descr': '<f8', 'fortran_order': False,
                                        'shape': (10 ** 6, 10 ** 6)})
    cases = {
        'npz header 1e6 x 1e6, 64 B': {'M': header.getvalue() + bytes(64)},
        'npz complex dense': {'M': np.eye(66) * (1 + 1j), 'K': np.eye(66)},
        'npz complex64': {'M': np.eye(66, dtype=np.complex64)},
        'npz complex sparse': {'format': np.array('csr'), 'shape': np.array([66, 66]),
                               'data': np.ones(66) * 1j, 'indices': np.arange(66),
                               'indptr': np.arange(67)},
        'npz sparse shape 1e12': {'format': np.array('csr'),
                                  'shape': np.array([10 ** 12, 10 ** 12]),
                                  'data': np.ones(3), 'indices': np.arange(3),
                                  'indptr': np.arange(4)},
        'npz 3-D array': {'M': np.zeros((3, 3, 3))},
        'npz object array': {'M': np.array([[None]], dtype=object)},
        'npz not a zip': b'PK\x03\x04',
    }
    for name, members in cases.items():
        if isinstance(members, bytes):
            path = a.write('x.npz', members)
        else:
            path = npz('x.npz', members)
        a.attack(s, name, ['import', 'matrices', *BOOM, '--mass', path], rss_mb=600)
    # OP4 (pyYeti): complex, binary and ASCII; a directory declaring 1e6 x 1e6.
    from pyyeti.nastran import op4
    grids = a.write('b.csv', 'id,x,y,z\n1,0,0,0\n')
    for binary in (True, False):
        path = a.path(f'c{int(binary)}.op4')
        op4.write(path, {'maa': np.eye(12) * (1 + 0.5j), 'kaa': np.eye(12)}, binary=binary)
        a.attack(s, f'op4 complex ({"binary" if binary else "ascii"})',
                 ['import', 'op4', path, '--boundary-grids', grids, '--name', 'b', '--parent',
                  'hub'], pattern='MAA is complex', rss_mb=600)
    path = a.path('big.op4')
    op4.write(path, {'maa': np.eye(6), 'kaa': np.eye(6)}, binary=False)
    lines = open(path).read().split('\n')
    lines[0] = '%8d%8d' % (10 ** 6, 10 ** 6) + lines[0][16:]
    end = next(k for k, line in enumerate(lines) if line.startswith('%8d%8d' % (7, 1)))
    lines[end] = '%8d' % (10 ** 6 + 1) + lines[end][8:]
    a.write('big.op4', '\n'.join(lines))
    a.attack(s, 'op4 directory 1e6 x 1e6',
             ['import', 'op4', path, '--boundary-grids', grids, '--name', 'b', '--parent',
              'hub'], pattern='needs about', rss_mb=600)
    # Grid tables and option values.
    grid_cases = {
        'grid id above int64': 'id,x,y,z\n99999999999999999999,0,0,0\n',
        'grid id text': 'id,x,y,z\nabc,0,0,0\n',
        'grid position 1e300': 'id,x,y,z\n1,1e300,0,0\n',
        'grid position inf': 'id,x,y,z\n1,inf,0,0\n',
        'grid rpy 90 (degrees)': 'id,x,y,z,roll,pitch,yaw\n1,0,0,0,90,0,0\n',
        'grid NUL byte': 'id,x,y,z\n1,0,0,0\x00\n',
    }
    for name, text in grid_cases.items():
        path = a.write('g.csv', text)
        a.attack(s, name, ['import', 'matrices', *BOOM, '--grids', path], rss_mb=600)
    path = a.write('gbin.csv', bytes(range(256)) * 40)
    a.attack(s, 'grid binary CSV', ['import', 'matrices', *BOOM, '--grids', path], rss_mb=600)
    for name, extra in {'--reference-point 1e300': ['--reference-point', '1e300,0,0'],
                        '--nodes 6,6': ['--nodes', '6,6'],
                        '--boundary 1,1': ['--boundary', '1,1'],
                        '--boundary above int64': ['--boundary', '9' * 25],
                        '--nodes above int64': ['--nodes', '9' * 25]}.items():
        a.attack(s, name, ['import', 'matrices', *BOOM, *extra, '-o', a.path('o.yaml')],
                 rss_mb=600)
    a.attack(s, 'import legitimate boom', ['import', 'matrices', *BOOM, '--nodes', '6,11',
                                           '-o', a.path('o.yaml')], expect='ok', rss_mb=600)
    dim = a.write('dim.mtx', BANNER + '100000000 100000000 1\n1 1 1.0\n')
    a.attack(s, 'mtx 1e8 x 1e8 with 11 grids', ['import', 'matrices', *BOOM, '--mass', dim],
             pattern='grids give 66 DOF', rss_mb=600)


def simulate_attacks(a):
    """Simulate and scenario sizes: steps, histories, events, bags."""
    s = 'simulate'
    base = ['simulate', EXAMPLE, '--wrench', 'Core=1,0,0,0,0,0']
    for name, extra in {'--duration 1e308 --dt 1e-308': ['--duration', '1e308', '--dt',
                                                         '1e-308'],
                        '--duration 1e300 --dt 1e-300': ['--duration', '1e300', '--dt',
                                                         '1e-300'],
                        '1e15 steps': ['--duration', '1e9', '--dt', '1e-6'],
                        '--articulation-step nan': ['--duration', '1', '--articulation-step',
                                                    'nan']}.items():
        a.attack(s, name, base + extra, rss_mb=400)

    # Memory per step: 2e5 Skylab steps in 150 MB (0.9 kB a step before: 250 MB).
    a.attack(s, '2e5 steps, no output', ['simulate', '--wrench', 'OWS=1,0,0,0,0,0',
                                         '--duration', '200000', '--dt', '1'], expect='ok',
             rss_mb=150, timeout=600)
    a.attack(s, '2e5 steps, --csv', ['simulate', '--wrench', 'OWS=1,0,0,0,0,0', '--duration',
                                     '200000', '--dt', '1', '--csv', a.path('o.csv')],
             expect='ok', rss_mb=150, timeout=900)
    # A history of 1e7 rows (the cap), then one above it.
    path = a.path('h1e7.csv')
    with open(path, 'w') as fh:
        fh.write('time,fx,fy,fz,mx,my,mz\n')
        for k in range(0, 10 ** 7, 10 ** 5):
            fh.write(''.join(f'{j},1,0,0,0,0,0\n' for j in range(k, k + 10 ** 5)))
    scen = a.write('h.yaml', f'events:\n- {{time: 0, wrench: {{frame: Core, file: {path}, '
                             'interpolation: held}}\n')
    a.attack(s, 'history of 1e7 rows', ['simulate', EXAMPLE, '--scenario', scen,
                                        '--duration', '5'], expect='ok', rss_mb=3500,
             timeout=900)
    with open(path, 'a') as fh:
        fh.write(f'{10 ** 7},1,0,0,0,0,0\n')
    a.attack(s, 'history of 1e7 + 1 rows', ['simulate', EXAMPLE, '--scenario', scen,
                                            '--duration', '5'], pattern='more than 10000000',
             rss_mb=3500, timeout=900)
    os.unlink(path)
    # Scenarios of many events: 1e6 (75 MB), 100,001 (under the size limit).
    for count, name in ((10 ** 6, 'scenario of 1e6 events'),
                        (100_001, 'scenario of 100,001 events')):
        path = a.path('events.yaml')
        with open(path, 'w') as fh:
            fh.write('events:\n')
            for i in range(count):
                fh.write(f'- {{time: {i * 1e-3!r}, wrench: {{frame: Core, value: '
                         f'[{i % 7}, 0, 0, 0, 0, 0]}}}}\n')
        a.attack(s, name, ['simulate', EXAMPLE, '--scenario', path, '--duration', '1'],
                 rss_mb=3000, timeout=600)
    os.unlink(path)
    # A bag of a linear history at 1e-6 s steps: 1e8 messages prepared (40 GB) before.
    hist = a.write('h2.csv', 'time,fx,fy,fz,mx,my,mz\n0,1,0,0,0,0,0\n100,0,0,0,0,0,0\n')
    scen = a.write('h2.yaml', f'events:\n- {{time: 0, wrench: {{frame: Core, file: {hist}}}}}\n')
    a.attack(s, '--bag of a linear history, dt 1e-6',
             ['simulate', EXAMPLE, '--scenario', scen, '--duration', '100', '--dt', '1e-6',
              '--bag', a.path('bag1')], pattern='for --bag a larger --dt', rss_mb=600)
    fifo = a.fifo('fifo.yaml')
    a.attack(s, 'scenario FIFO', ['simulate', EXAMPLE, '--scenario', fifo, '--duration', '1'],
             pattern='FIFO', rss_mb=400, timeout=60)
    a.attack(s, 'history FIFO', ['simulate', EXAMPLE, '--scenario', a.write(
        'hf.yaml', f'events:\n- {{time: 0, wrench: {{frame: Core, file: {fifo}}}}}\n'),
        '--duration', '1'], pattern='FIFO', rss_mb=400, timeout=60)


def campaign_attacks(a):
    """Campaign grids, --resume against lying tables, special files, report names."""
    import yaml
    s = 'campaign'
    spec = {'format_version': 1, 'model': EXAMPLE, 'seed': 5, 'samples': 4, 'duration': 0.3,
            'dt': 0.05, 'dispersions': [{'parameter': 'stiffness:Lab',
                                         'distribution': 'normal', 'sigma': 0.1}],
            'cases': [{'name': n, 'events': [{'time': 0.0, 'wrench': {
                'frame': 'docking_port', 'value': [v, 0, 0, 0, 0, 0]}}]}
                for n, v in (('push', 100), ('pull', -100))],
            'record': {'frequencies': 2}}

    def camp(name, **changes):
        data = dict(spec, **changes)
        return a.write(name, yaml.safe_dump(data))

    for name, grid, samples in (('grid of 10^8 points', {f'k{i}': list(range(10))
                                                         for i in range(8)}, 1),
                                ('grid of 10^5 + 1 points', {'k': list(range(100001))}, 1),
                                ('1e4 cases x 1001 samples', {'k': list(range(10000))},
                                 1001)):
        path = camp('grid.yaml', samples=samples, cases=[
            {'name': 'g', 'grid': grid, 'events': [{'time': 0.0, 'wrench': {
                'frame': 'docking_port', 'value': ['${k0}' if 'k0' in grid else '${k}', 0, 0,
                                                   0, 0, 0]}}]}])
        a.attack(s, name, ['campaign', path, '--serial', '-o', a.path('g_out')],
                 pattern='more than 1e\\+05 cases or 1e\\+07 runs', rss_mb=600)
    path = camp('steps.yaml', duration=1e308, dt=1e-308)
    a.attack(s, 'duration 1e308, dt 1e-308', ['campaign', path, '--serial', '-o',
                                              a.path('s_out')], pattern='inf steps',
             rss_mb=600)
    good = camp('small.yaml')
    straight = a.path('straight')
    a.attack(s, 'straight through (reference)', ['campaign', good, '--serial', '--quiet', '-o',
                                                 straight], expect='ok', rss_mb=600)
    want = open(os.path.join(straight, 'runs.csv'), 'rb').read()

    def edit(row, col, value):
        def mutate(lines):
            cells = lines[row].split(',')
            cells[col] = value
            lines[row] = ','.join(cells)
            return lines
        return mutate

    mutations = {
        'run edited to a pending run': edit(1, 0, '6'),
        'run 99999': edit(2, 0, '99999'), 'run -5': edit(2, 0, '-5'),
        'run abc': edit(2, 0, 'abc'), 'seed edited': edit(3, 2, '12345'),
        'case edited': edit(4, 1, 'pull'), 'factor edited': edit(1, 3, '1.5'),
        'quantity not a number': edit(5, 4, 'abc'), 'quantity nan': edit(5, 5, 'nan'),
        'row twice, same': lambda lines: lines + [lines[3]],
        'row twice, other values': lambda lines: lines + [lines[3].replace(',', ',1', 1)],
        'binary tail': lambda lines: lines + ['\x00\xff\xfe garbage'],
        'cut last line': lambda lines: lines + [lines[2][:20]],
    }
    for name, mutate in mutations.items():
        out = a.path('resume')
        shutil.rmtree(out, ignore_errors=True)
        status = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', good,
                                 '--serial', '--quiet', '-o', out, '--limit', '5'],
                                capture_output=True, cwd=ROOT).returncode
        assert status == 0
        table = os.path.join(out, 'runs.csv')
        lines = open(table, encoding='latin-1').read().split('\n')[:-1]
        text = '\n'.join(mutate(lines))
        with open(table, 'w', encoding='latin-1') as fh:
            fh.write(text + ('' if name == 'cut last line' else '\n'))

        def same(status, out_text, err, table=table):
            got = open(table, 'rb').read()
            if got != want:
                return 'resumed table differs from the straight-through one'
            if 'taken out' not in err and 'kept once' not in err:
                return 'no problem line'
            return None
        a.attack(s, f'resume: {name}', ['campaign', good, '--serial', '--quiet', '-o', out,
                                        '--resume'], expect='ok', check=same, rss_mb=600)
    for which in ('runs.csv', 'campaign.json'):
        out = a.path('fifo_out')
        shutil.rmtree(out, ignore_errors=True)
        subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', good, '--serial',
                        '--quiet', '-o', out, '--limit', '3'], capture_output=True, cwd=ROOT)
        target = os.path.join(out, which)
        os.unlink(target)
        os.mkfifo(target)
        a.attack(s, f'resume: {which} a FIFO',
                 ['campaign', good, '--serial', '-o', out, '--resume'], pattern='FIFO',
                 rss_mb=600, timeout=60)
        a.attack(s, f'report: {which} a FIFO', ['campaign', 'report', out], pattern='FIFO',
                 rss_mb=600, timeout=60)
    names = camp('names.yaml', samples=3, cases=[
        {'name': n, 'events': [{'time': 0.0, 'wrench': {'frame': 'docking_port',
                                                        'value': [v, 0, 0, 0, 0, 0]}}]}
        for n, v in (('a b', 100), ('a_b', -100), ('x' * 5000, 50))],
        record={'frequencies': 2, 'interface_loads': True})
    out = a.path('names_out')
    shutil.rmtree(out, ignore_errors=True)
    subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'campaign', names, '--serial',
                    '--quiet', '-o', out], capture_output=True, cwd=ROOT)

    def distinct(status, out_text, err):
        pictures = [f for f in os.listdir(out) if f.startswith('envelope_')]
        return None if len(pictures) == 3 else f'{len(pictures)} envelope pictures, not 3'
    a.attack(s, 'report: a b, a_b and 5,000 characters', ['campaign', 'report', out],
             expect='ok', check=distinct, rss_mb=800)
    table = os.path.join(out, 'runs.csv')
    lines = open(table).read().split('\n')
    lines[2] = ','.join(lines[2].split(',')[:4] + ['12 kHz'] + lines[2].split(',')[5:])
    open(table, 'w').write('\n'.join(lines))
    a.attack(s, 'report: a cell not a number', ['campaign', 'report', out],
             pattern='is not a number', rss_mb=800)


def replay_attacks(a):
    """Bags and replay: timing options, special files, a span of 1e18 ns."""
    s = 'replay'
    bag = a.path('bag')
    shutil.rmtree(bag, ignore_errors=True)
    subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'simulate', EXAMPLE, '--wrench',
                    'Core=10,0,0,0,0,0', '--duration', '0.2', '--bag', bag],
                   capture_output=True, cwd=ROOT, check=True)
    timing = {'--rate 1e-300': ['--rate', '1e-300'], '--rate 1e300': ['--rate', '1e300'],
              '--hold 1e-9': ['--hold', '1e-9'], '--hold 1e300': ['--hold', '1e300'],
              '--hold 1e-4': ['--hold', '1e-4']}
    for name, extra in timing.items():
        a.attack(s, name, ['replay', bag, '--wait', '0', *extra], rss_mb=400)
    for what in ('metadata.yaml', 'storage'):
        copy = a.path('bagcopy')
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(bag, copy)
        target = os.path.join(copy, 'metadata.yaml') if what == 'metadata.yaml' else next(
            os.path.join(copy, f) for f in os.listdir(copy) if f.endswith('.mcap'))
        os.unlink(target)
        os.mkfifo(target)
        a.attack(s, f'{what} a FIFO', ['replay', copy, '--wait', '0'], pattern='FIFO',
                 rss_mb=400, timeout=60)
    copy = a.path('bagcopy')
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(bag, copy)
    os.unlink(os.path.join(copy, 'metadata.yaml'))
    os.symlink('/dev/zero', os.path.join(copy, 'metadata.yaml'))
    a.attack(s, 'metadata.yaml -> /dev/zero', ['replay', copy, '--wait', '0'],
             pattern='character device', rss_mb=400, timeout=60)
    # One message at 1e18 ns (a run of 1e9 s in one step): the replay plan is generated as it
    # goes; stopped by SIGINT after 20 s, in bounded memory.
    long_bag = a.path('longbag')
    shutil.rmtree(long_bag, ignore_errors=True)
    subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'simulate', EXAMPLE, '--wrench',
                    'Core=10,0,0,0,0,0', '--duration', '1e9', '--dt', '1e9', '--bag',
                    long_bag], capture_output=True, cwd=ROOT, check=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for hold in ('0.1', '0.001'):
        a.attack(s, f'bag span 1e18 ns, --hold {hold}', ['replay', long_bag, '--wait', '0',
                                                         '--hold', hold],
                 expect='interrupted', rss_mb=400, env=env, interrupt_after=20)


def plant_attacks(a):
    """Plant and bode numbers."""
    s = 'plant'
    for dt in ('1e300', '1e200', '1e150', '1e7'):
        a.attack(s, f'plant --discrete {dt}', ['plant', EXAMPLE, '--input', 'Core', '--output',
                                               'load:Lab', '--discrete', dt, '-o',
                                               a.path('p.npz')], rss_mb=600)
    a.attack(s, 'plant --discrete 1e6 (the bound)', ['plant', EXAMPLE, '--input', 'Core',
                                                     '--output', 'load:Lab', '--discrete',
                                                     '1e6', '-o', a.path('p.npz')],
             expect='ok', rss_mb=600)
    bode = ['bode', EXAMPLE, '--input', 'Core', '--output', 'load:Lab:fx', '--csv',
            a.path('b.csv')]
    for name, extra in {'--points 1e9': ['--points', '1000000000'],
                        '--fmin 1e-300 --fmax 1e300': ['--fmin', '1e-300', '--fmax', '1e300'],
                        '--fmax 1e300': ['--fmax', '1e300'],
                        '--fmin 1e-300': ['--fmin', '1e-300']}.items():
        a.attack(s, f'bode {name}', bode + extra, rss_mb=600)
    a.attack(s, 'bode --fmin 1e-9 --fmax 1e9 with a picture', bode + [
        '--fmin', '1e-9', '--fmax', '1e9', '-o', a.path('b.png')], expect='ok', rss_mb=800)


def worker_attacks(a):
    """Close the re-synthesis worker's pipes at each moment (its stderr must stay empty)."""
    s = 'worker'
    from multiprocessing.connection import Connection

    def start():
        to_child, child_in = os.pipe()[::-1]
        child_out, from_child = os.pipe()[::-1]
        proc = subprocess.Popen([sys.executable, '-m', 'discus_ros.core.realtime.resynthesis_worker',
                                 str(child_in), str(child_out), '0'],
                                pass_fds=(child_in, child_out), stderr=subprocess.PIPE,
                                cwd=ROOT)
        os.close(child_in)
        os.close(child_out)
        return proc, Connection(to_child, readable=False), Connection(from_child,
                                                                      writable=False)

    def record(name, proc):
        _, err = proc.communicate(timeout=120)
        held = proc.returncode == 0 and not err
        a.results.append(Outcome(s, name, held, err.decode()[-140:] if err else ''))
        print(f'{"held" if held else "FAIL"}  {s:<10} {name:<38} status {proc.returncode}',
              flush=True)

    proc, send, recv = start()
    send.close()
    recv.close()
    record('closed before ready', proc)
    proc, send, recv = start()
    recv.recv()
    send.close()
    recv.close()
    record('closed while waiting', proc)
    for name, request in (('closed while answering', (time.sleep, (0.3,))),
                          ('closed while answering an error', (int, ('x',)))):
        proc, send, recv = start()
        recv.recv()
        send.send(request)
        recv.close()
        send.close()
        record(name, proc)
    proc = subprocess.Popen([sys.executable, '-c', 'from discus_ros.core.realtime.resynthesis_worker import '
                             'ModelWorker\nw = ModelWorker(start=True)\nw.close()\n'],
                            stderr=subprocess.PIPE, cwd=ROOT)
    record('ModelWorker started and closed at once', proc)


SURFACES = {'fe': fe_attacks, 'simulate': simulate_attacks, 'campaign': campaign_attacks,
            'replay': replay_attacks, 'plant': plant_attacks, 'worker': worker_attacks}


def main(argv=None):
    """Run the attacks; print the counts; return 1 if one failed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--surface', choices=sorted(SURFACES), action='append')
    parser.add_argument('--limit-gb', type=float, default=12.0)
    parser.add_argument('--domain-id', type=int,
                        default=int(os.environ.get('DISCUS_TEST_DOMAIN_ID', '140')))
    args = parser.parse_args(argv)
    work = tempfile.mkdtemp(prefix='discus-attack-')
    attacks = Attacks(work, args.limit_gb, args.domain_id)
    try:
        for name in args.surface or SURFACES:
            SURFACES[name](attacks)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print()
    failed = 0
    for name in args.surface or SURFACES:
        got = [r for r in attacks.results if r.surface == name]
        held = sum(r.held for r in got)
        failed += len(got) - held
        print(f'{name:<10} tried {len(got):3d}  held {held:3d}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
