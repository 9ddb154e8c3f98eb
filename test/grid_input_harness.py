"""
Wrenches arriving at arbitrary times on a 1 ms grid, and the input rule applied by hand.

``events()`` is the timeline (frames, wrenches, arrival and stamp times after ``ORIGIN``);
``by_hand(periods)`` the wrenches acting in each period under the integrator's rule, written
out by hand: each period carries the latest wrench that arrived by its start, unless its
stamp is older than the timeout (6 ms) then. Shared by the real-time and load-peak tests.
"""

MS = 1000000                  # ns
W1 = [200.0, 50.0, -30.0, 5.0, 0.0, 20.0]
W2 = [0.0, 3.0, 2.0, 0.5, 0.0, 0.0]
W3 = [-120.0, 0.0, 40.0, 0.0, 30.0, 0.0]
ZERO = [0.0] * 6
ORIGIN = 5 * 10 ** 9          # grid origin (ns): an arbitrary clock reading


def events():
    """Return [(frame, wrench, arrival ns after ORIGIN, stamp ns after ORIGIN or None)]."""
    return [
        ('docking_port', W1, 300000, None),           # off grid: acts from 1 ms
        ('WingA/tip', W2, 2 * MS, 1500000),           # on grid: acts from 2 ms; stamp 1.5 ms
        ('docking_port', W3, 4700000, None),          # replaces W1 from 5 ms
        ('docking_port', ZERO, 5200000, None),        # a 0.5 ms pulse of W3 ... held 1 period
        ('Core', W3, 9999999, None),                  # 1 ns before 10 ms: acts from 10 ms
    ]


def by_hand(periods):
    """Return [(h, wrenches)] per 1 ms period, the input rule applied by hand (timeout 6 ms)."""
    out = []
    for k in range(periods):
        w = {}
        if 1 <= k <= 11:                 # the zero wrench (stamp 5.2 ms) times out too
            w['docking_port'] = W1 if k < 5 else (W3 if k < 6 else ZERO)
        if 2 <= k <= 7:                  # stamp 1.5 ms + 6 ms timeout: still acts at 7 ms
            w['WingA/tip'] = W2
        if k >= 10:
            w['Core'] = W3
        out.append((1e-3, w))
    return out
