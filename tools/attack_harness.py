"""
The runner of tools/attack_sizes.py and the table of what held.

One ``discus`` process per attack, under an address-space limit and a timeout, measured alone
(its peak resident set from ``wait4``).
"""

from dataclasses import dataclass
import os
import re
import resource
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@dataclass
class Outcome:
    """What one attack did."""

    surface: str
    name: str
    held: bool
    detail: str


def run(argv, limit_gb, timeout, env=None, interrupt_after=None):
    """Run ``discus argv``; return (status, stdout, stderr, peak RSS MB, seconds)."""
    def limits():
        size = int(limit_gb * 2 ** 30)
        resource.setrlimit(resource.RLIMIT_AS, (size, size))

    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, '-m', 'discus_ros.cli', *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
                            preexec_fn=limits, env=env)
    try:
        out, err = proc.communicate(timeout=interrupt_after or timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT if interrupt_after else signal.SIGKILL)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        if not interrupt_after:
            err = err + b'\n(timed out)'
    seconds = time.monotonic() - start
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return proc.returncode, out.decode(errors='replace'), err.decode(errors='replace'), \
        usage.ru_maxrss / 1024, seconds


class Attacks:
    """The attack table and its runner."""

    def __init__(self, work, limit_gb, domain):
        self.work = work
        self.limit_gb = limit_gb
        self.domain = domain
        self.results = []

    def path(self, name):
        return os.path.join(self.work, name)

    def write(self, name, data):
        path = self.path(name)
        with open(path, 'wb' if isinstance(data, bytes) else 'w') as fh:
            fh.write(data)
        return path

    def fifo(self, name):
        path = self.path(name)
        if os.path.lexists(path):
            os.unlink(path)
        os.mkfifo(path)
        return path

    def attack(self, surface, name, argv, expect='refuse', pattern=None, rss_mb=1500,
               timeout=180, check=None, env=None, interrupt_after=None):
        """Run one attack; record whether it held."""
        # Each run is measured alone: RUSAGE_CHILDREN is a maximum over finished children,
        # so the attacks run from a fresh helper process each (see main).
        status, out, err, rss, seconds = _isolated(argv, self.limit_gb, timeout, env,
                                                   interrupt_after)
        lines = err.strip().splitlines()
        problems = []
        if 'Traceback' in err or 'MemoryError' in err:
            problems.append('traceback')
        if '(timed out)' in err:
            problems.append(f'timed out after {timeout} s')
        if expect == 'refuse':
            if status != 2 or len(lines) != 1:
                problems.append(f'status {status}, {len(lines)} stderr lines')
            elif pattern and not re.search(pattern, lines[0]):
                problems.append(f'message {lines[0][:160]!r}')
        elif expect == 'ok' and status != 0:
            problems.append(f'status {status}: {err.strip()[-200:]}')
        elif expect == 'interrupted' and status not in (0, 130):
            problems.append(f'status {status}')
        if rss > rss_mb:
            problems.append(f'peak RSS {rss:.0f} MB > {rss_mb} MB')
        if check is not None and not problems:
            extra = check(status, out, err)
            if extra:
                problems.append(extra)
        held = not problems
        detail = (lines[0][:140] if lines else out.strip().splitlines()[-1][:140]
                  if out.strip() else '') if held else '; '.join(problems)
        self.results.append(Outcome(surface, name, held, detail))
        print(f'{"held" if held else "FAIL"}  {surface:<10} {name:<38} {rss:6.0f} MB '
              f'{seconds:6.1f} s  {detail}', flush=True)


def _isolated(argv, limit_gb, timeout, env, interrupt_after):
    """Run :func:`run` in a child Python so that its RUSAGE_CHILDREN is this attack's alone."""
    import json
    code = ('import json, sys; sys.path.insert(0, %r); import importlib.util as u; '
            's = u.spec_from_file_location("a", %r); m = u.module_from_spec(s); '
            's.loader.exec_module(m); '
            'print(json.dumps(m.run(%r, %r, %r, %s, %r)))'
            % (ROOT, os.path.abspath(__file__), list(map(str, argv)), limit_gb, timeout,
               'None' if env is None else repr(env), interrupt_after))
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=timeout + 120)
    return tuple(json.loads(proc.stdout.strip().splitlines()[-1]))
