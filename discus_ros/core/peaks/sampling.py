r"""
The loads of every state a :class:`~discus_ros.core.realtime.time_grid.GridIntegrator` passes.

The integrator steps period by period; a :class:`LoadSampler` beside it keeps, for each run of
periods under one input (a *segment*), only its first state, the input and how many periods it
lasted: the states of its periods are rebuilt when the samples are taken, in one vectorised
step with the exact discretisation of 1 to :data:`CHUNK` periods
(:func:`~discus_ros.core.response.discretisation.step_table`), and their loads with the model's
load recovery. So the per-period loop of the integration costs nothing more; an advance costs
one copy of the state and, at the take, a few array operations per segment (and the samples
equal the stepped states to rounding: the table composes the same exact steps). Which samples
(the rules in :mod:`discus_ros.core.realtime.time_grid`): the end of every period with the
input held over it, the start of a segment whose input changed there, the ends of merged steps
after a stall, and the state held at the end of an advance (its loads are the simulator's own
outputs, computed once for an output there too).
"""

import numpy as np

from .running import LoadPeaks
from ..response import step_table

#: Segments or states kept before they are folded into peaks (memory stays bounded), and
#: the rows of the table of exact steps.
CHUNK = 256


class LoadSampler:
    """
    Keep what the loads of every state passed need; give them at :meth:`take`.

    Parameters
    ----------
    simulator : ResponseSimulator
        The integrator's simulator (its model's modes and load recovery are used).
    period_ns : int
        The grid period (ns); may be changed between advances.

    """

    def __init__(self, simulator, period_ns):
        self.simulator = simulator
        self.period_ns = int(period_ns)
        self._states = []       # (time_ns, x, v, input): single states (merged steps)
        self._segments = []     # [start ns, x, v, input, first, last] (see start)
        self._folded = None     # LoadPeaks of samples folded since the last take
        self._final_ns = None   # grid time of the state held at the end of the last advance
        self._final_in_segment = False      # its loads rebuilt with the last segment's
        self._recovery = None
        self._table = None      # (period ns, the six step_table arrays)

    # ------------------------------------------------------------------ keeping

    def state(self, time_ns, u):
        """Keep the simulator's state at ``time_ns`` with the input ``u`` (one sample)."""
        x, v = self.simulator.modal_coordinates()
        self._states.append((int(time_ns), x, v, u))
        if len(self._states) >= CHUNK:
            self._fold()

    def start(self, time_ns, u, with_start):
        """
        Start a segment at ``time_ns``, the simulator's state then, under the input ``u``.

        Its samples are the states ``first`` to ``last`` periods after the start: from 0
        (the start itself) when ``with_start`` (the input changed there), else from 1;
        ``last`` is set by :meth:`close`. Returns the segment.
        """
        if len(self._segments) >= CHUNK:
            self._fold()
        x, v = self.simulator.modal_coordinates()
        segment = [int(time_ns), x, v, u, 0 if with_start else 1, -1]
        self._segments.append(segment)
        return segment

    def close(self, segment, time_ns, final=False):
        """
        End ``segment`` at ``time_ns``; ``final``: that state is the final sample.

        The final sample's loads are the simulator's outputs; when the segment has other
        samples they are rebuilt with them (one array operation fewer at the take).
        """
        steps = (int(time_ns) - segment[0]) // self.period_ns
        segment[5] = steps - 1 if final and steps - 1 < segment[4] else steps
        self._final_in_segment = final and segment[5] == steps

    def final(self, time_ns):
        """Note the state held at ``time_ns`` (the end of an advance) as the final sample."""
        self._final_ns = int(time_ns)

    def settle(self, u):
        """
        Before the simulator moves on: a final sample not taken yet becomes a state kept.

        ``u`` is the input held with it. (The node takes the samples after every advance;
        a caller advancing twice in between loses nothing either.)
        """
        if self._final_ns is not None:
            if not self._final_in_segment:
                self.state(self._final_ns, u)
            self._final_ns, self._final_in_segment = None, False

    # ------------------------------------------------------------------ taking

    def take(self):
        """
        Return the samples since the last call: (LoadPeaks or None, samples, final).

        The first holds the peaks of samples folded during a long catch-up; ``samples``
        is [(times (S,), loads (S, C, 6))] of the others; ``final`` is ``(time_ns, loads
        (C, 6))`` of the state held at the end of the last advance (the simulator's
        outputs), or None. Loads in ``interface_names`` order. Call it before the
        simulator changes model (the samples are rebuilt on the model in service).
        """
        samples = self._samples()
        folded, self._folded = self._folded, None
        final, self._final_ns = self._final_ns, None
        if final is not None and self._final_in_segment:
            final = None                # (a segment's last sample)
        if final is not None:
            final = (final, self.simulator.interface_load_array())
        self._final_in_segment = False
        return folded, samples, final

    def _samples(self, closed_only=False):
        """Return [(times, loads)] of the states and segments kept, and forget them."""
        out = []
        states, self._states = self._states, []
        if states:
            model = self.simulator.model
            n, rows = model.n_modal, model.n_load_rows
            loads = self._recovery_of_loads().apply(
                np.array([s[1] for s in states]), np.array([s[2] for s in states]),
                np.array([s[3][n:n + rows] for s in states]))
            out.append(([s[0] for s in states], loads.reshape(len(states), -1, 6)))
        segments = self._segments
        keep = segments[-1:] if closed_only and segments and segments[-1][5] < 0 else []
        for segment in segments[:len(segments) - len(keep)]:
            samples = self._segment_samples(segment)
            if samples is not None:
                out.append(samples)
        self._segments = keep
        return out

    def _fold(self):
        """Fold what is kept (but a segment still open) into peaks."""
        if self._folded is None:
            self._folded = LoadPeaks()
        names = self.simulator.model.interface_names
        for times, loads in self._samples(closed_only=True):
            self._folded.observe(names, times, loads)

    def _recovery_of_loads(self):
        if self._recovery is None:
            model = self.simulator.model
            self._recovery = model.recovery.select(0, model.n_load_rows)
        return self._recovery

    def _steps(self):
        """Return the exact steps of 1 to CHUNK periods (step_table, cached per period)."""
        cached = self._table
        if cached is None or cached[0] != self.period_ns:
            model = self.simulator.model
            cached = self._table = (self.period_ns, step_table(
                model.omega_rad_s, model.damping, self.period_ns * 1e-9, CHUNK))
        return cached[1]

    def _segment_samples(self, segment):
        """Return (times (S,), loads (S, C, 6)) of a closed segment, or None (no sample)."""
        start, x, v, u, first, last = segment
        if last < first:
            return None
        model = self.simulator.model
        n, rows = model.n_modal, model.n_load_rows
        xs, vs = ([x[None]], [v[None]]) if first == 0 else ([], [])
        a11, a12, a21, a22, g1, g2 = self._steps()
        force = u[:n]
        done = 0
        while done < last:
            k = min(CHUNK, last - done)
            # The states 1 to k periods on (row j: j + 1 periods), the input held throughout.
            xk = a11[:k] * x + a12[:k] * v + g1[:k] * force
            vk = a21[:k] * x + a22[:k] * v + g2[:k] * force
            xs.append(xk)
            vs.append(vk)
            x, v = xk[-1], vk[-1]
            done += k
        loads = self._recovery_of_loads().apply(np.concatenate(xs), np.concatenate(vs),
                                                u[n:n + rows])
        times = start + self.period_ns * np.arange(first, last + 1, dtype=np.int64)
        return times, loads.reshape(len(times), -1, 6)
