r"""
The response with the loops closed: a response simulator whose step is the closed loop's.

:class:`ClosedLoopSimulator` (a :class:`~discus_ros.core.response.simulator.ResponseSimulator`)
keeps the modal state *(y, y')* of its response model and the controller states :math:`x_c`,
and advances them with the closed loop of :class:`~discus_ros.core.control.loop.ClosedLoop`:

* ``exact`` (default): the exact zero-order hold of the continuous closed loop,
  :math:`X^+ = \Phi X + \Gamma r` (:meth:`ClosedLoop.discretise
  <discus_ros.core.control.loop.ClosedLoop.discretise>`), the external input held over the
  step, the control law continuous: the state after each step is the exact response of the
  linear closed loop, for any step. :meth:`~ClosedLoopSimulator.step_input` takes it in the
  closed loop's modal coordinates (:mod:`.modal_step`: element-wise, where that form is well
  conditioned and reproduces the closed loop), forming the state only when it is read;
* ``sampled``: a digital controller at the step rate. At each step's start the loops read
  their signals and set their wrench, held over the step (zero-order hold); the structure
  then takes the open-loop exact step under the external input plus that wrench, and the
  controller states the exact step of the controller's own equations under the signals
  read. This is a flight computer's loop; its sample delay is half a step.

Everything the response simulator gives (loads, poses, the rigid body, batch runs with peaks,
configuration changes) works unchanged: the outputs are the recovery with the input acting
now, the external input plus the loops' wrench (:attr:`ClosedLoopSimulator.held_input`).
:meth:`ClosedLoopSimulator.reconfigure` carries the controller states of the loops that
stay active by their names (a loop that becomes active starts at zero) and closes the loops
of the new configuration. With no loop active the steps are the response simulator's own.

:func:`simulator_for` returns the simulator a model needs.
"""

import threading

import numpy as np

from .loop import ClosedLoop
from ..errors import InputError
from ..response import (checked_dt, chunk_result, InternalPeaks, joined_result,
                        ResponseSimulator, STATE_LIMIT, track_peaks)

__all__ = ['ClosedLoopSimulator', 'simulator_for']

#: Closed loops kept by one simulator (models of the configurations in use).
_LOOP_CACHE = 8
#: Guards the simulators' closed-loop caches (prepare_model runs on another thread).
_CACHE_LOCK = threading.Lock()


def simulator_for(model, sampled=False):
    """Return a :class:`ClosedLoopSimulator` if the model has control loops, else a plain one."""
    if model.station.control:
        return ClosedLoopSimulator(model, sampled=sampled)
    return ResponseSimulator(model)


class ClosedLoopSimulator(ResponseSimulator):
    """
    State of a response with the model's control loops closed, and its stepping.

    The state ``[x; v; xc]`` is one vector (the parts are views of it); after a step in the
    closed loop's modal coordinates it is formed from them when it is next read
    (:meth:`_fresh`).

    Parameters
    ----------
    model : ResponseModel
        The precomputed model; the simulator starts at rest.
    sampled : bool
        A digital controller at the step rate (module docstring) instead of the exact
        continuous closed loop.
    factors, scale : optional
        Gain factors per loop (:class:`~discus_ros.core.control.loop.ClosedLoop`).
    modal : bool
        Take the exact steps in the closed loop's modal coordinates where that form is well
        conditioned (default; False: always the dense product of the transition matrix).

    Attributes
    ----------
    loop : ClosedLoop
        The closed loop of the current model.

    """

    #: Whether the modal coordinates are ahead of the state vector (class default: no).
    _ahead = False

    def __init__(self, model, sampled=False, factors=None, scale='gain', modal=True):
        self._s = self._form = None
        super().__init__(model)
        self.sampled, self.modal = bool(sampled), bool(modal)
        self._factors, self._scale = factors, scale
        self._loops = {}
        self._install(model, None)

    # ------------------------------------------------------------------ state

    def _closed(self, model):
        key = id(model)
        with _CACHE_LOCK:
            found = self._loops.get(key)
        if found is None or found[0] is not model:
            found = (model, ClosedLoop(model, factors=self._factors, scale=self._scale))
            with _CACHE_LOCK:
                if len(self._loops) >= _LOOP_CACHE:
                    self._loops.pop(next(iter(self._loops)))
                self._loops[key] = found
        return found[1]

    def prepare_model(self, model):
        """
        Close the loops of ``model`` and form their modal step ahead (any thread).

        :meth:`reconfigure` to ``model`` then finds them ready: the integration does not
        wait some 50 ms (Skylab) for the closed loop's modal form at its first step there.
        """
        loop = self._closed(model)
        if self.modal and not (self.sampled or loop.is_open):
            loop.modal_step()

    def _install(self, model, carried):
        """Close the loops of ``model``; controller states by name from ``carried``."""
        self.loop = self._closed(model)
        names = self.loop.controller.state_names
        carried = carried or {}
        xc = np.array([carried.get(n, 0.0) for n in names], dtype=float)
        self._ext = np.zeros(model.input_maps.shape[1])
        self._cache = (None, None, None)
        self._ctrl_steps = {}
        self._adopt(self._x, self._v, xc)

    def _adopt(self, x, v, xc):
        """Make ``[x; v; xc]`` the state (one vector; the parts are views of it)."""
        self._set_big(np.concatenate([x, v, xc]))

    def _set_big(self, big, held=None):
        self._views(big)
        self._form = None                   # the modal coordinates are stale
        self._held, self._out, self._feed_ok = held, None, False

    def _views(self, big):
        n = self._n
        self._ahead = False
        self._big, self._xs, self._vs, self._xcs = big, big[:n], big[n:2 * n], big[2 * n:]

    def _fresh(self):
        """Form the state vector from the modal coordinates if they are ahead of it."""
        if self._ahead:
            self._views(self._form.W @ self._s)

    def _part(name):
        def get(self):
            if self._ahead:
                self._fresh()
            return getattr(self, name)

        def put(self, value):       # the response simulator's writes (then _adopt)
            if self._ahead:
                self._fresh()
            setattr(self, name, value)
        return property(get, put)

    _X, _x, _v, _xc = _part('_big'), _part('_xs'), _part('_vs'), _part('_xcs')
    del _part

    def _inputs(self, u, dt):
        """Return the products of the held input (cached for the same ``u`` object and step)."""
        key_u, _, found = self._cache
        loop = self.loop
        if key_u is not u:
            r = loop.reduced_input(u)
            found = {'r': r, 'Ur': loop.Ur @ r}
            self._cache = (u, None, found)
        if dt is not None and found.get('dt') != dt:
            for key in ('phi', 'g', 'gs'):      # the step's products: for this dt when asked
                found.pop(key, None)
            if self.sampled:
                found['Yr'] = loop.Yr @ found['r']
            found['dt'] = dt
        return found

    def _dense(self, found):
        """Return ``(Phi, Gamma r)`` of the dense exact step of ``found`` (cached in it)."""
        if 'phi' not in found:
            phi, gamma = self.loop.discretise(found['dt'])
            found['phi'], found['g'] = phi, gamma @ found['r']
        return found['phi'], found['g']

    def _wrench(self):
        """Return the loops' wrench acting now (held over a sampled step, else the law's)."""
        if self._held is not None:
            return self._held
        return self.loop.Ux @ self._X + self._inputs(self._ext, None)['Ur']

    @property
    def held_input(self):
        """Return the input vector acting now (external input plus the loops' wrench)."""
        if self.loop.is_open:
            return self._feed
        if not self._feed_ok:
            self._feed = self._ext + self.loop.input_columns @ self._wrench()
            self._feed_ok = True
        return self._feed

    def _outputs(self):
        if self.loop.is_open:
            return super()._outputs()
        if self._out is None:
            if self._ahead:         # from the modal coordinates, the state not formed
                found = self._inputs(self._ext, None)
                feed = found.get('feed_s')
                if feed is None:
                    feed = found['feed_s'] = (self._ext[self._n:] + self.loop.input_columns[
                        self._n:] @ found['Ur'])
                self._out = self.loop.modal_recovery().apply(self._s, self._s, feed)
            else:
                feed = self.held_input
                self._out = self.model.recovery.apply(self._x, self._v, feed[self._n:])
        return self._out

    @property
    def external_input(self):
        """Return the external input vector held (without the loops' wrench)."""
        return self._ext

    @property
    def controller_state(self):
        """Return the controller states (copy), named by ``loop.controller.state_names``."""
        return self._xc.copy()

    def set_controller_state(self, state):
        """Set the controller states (finite numbers, one per state name)."""
        s = np.asarray(state, dtype=float)
        if s.shape != self._xc.shape or not np.all(np.isfinite(s)):
            raise InputError(f'controller state: expected {self._xc.size} finite numbers')
        self._adopt(self._x, self._v, s)

    def loop_wrenches(self):
        """Return {``FRAME.COMPONENT``: value} of the loops' wrench components acting now."""
        if self.loop.is_open:
            return {}
        return dict(zip(self.loop.controller.output_names, self._wrench().tolist()))

    def reset(self):
        """Put the station at rest at time 0, no wrench, the controller states at zero."""
        super().reset()
        self._ext = np.zeros_like(self._ext)
        self._adopt(self._x, self._v, np.zeros_like(self._xc))

    def set_modal_state(self, state):
        """Set the modal state (the layout of :attr:`modal_state`); controller states kept."""
        super().set_modal_state(state)
        self._adopt(self._x, self._v, self._xc)

    def reconfigure(self, model, x, v):
        """
        Continue on another model from the modal state ``(x, v)``, the loops closed there.

        The controller states of the loops active before and after are kept (by name); the
        held input is cleared, as for the response simulator.
        """
        carried = dict(zip(self.loop.controller.state_names, self._xc))
        super().reconfigure(model, x, v)
        self._install(model, carried)

    def health(self):
        """Return None when the state is physical, else why not (controller states too)."""
        if self._ahead:
            # The modal coordinates bound the state: |X| <= |W|_inf |s|_max.
            for name, vec, gain in (('modal state', self._s, self._form.gain),
                                    ('outputs', self._outputs(), 1.0)):
                big = abs(vec).max() * gain if vec.size else 0.0
                if not big <= STATE_LIMIT:      # NaN too
                    return f'{name} beyond {STATE_LIMIT:g}' if big < np.inf else \
                        f'{name} not finite'
            return None
        found = super().health()
        if found is not None:
            return found
        big = abs(self._xc).max() if self._xc.size else 0.0
        if not big <= STATE_LIMIT:
            return ('controller state not finite' if not big < np.inf else
                    f'controller state beyond {STATE_LIMIT:g}')
        return None

    # ------------------------------------------------------------------ stepping

    def hold_input(self, u):
        """Set the external input acting now (the loops' wrench follows it at once)."""
        if self.loop.is_open:
            super().hold_input(u)
        self._ext = u
        self._held, self._out, self._feed_ok = None, None, False

    def _controller_step(self, dt):
        """Return (Ad, Bd) of the controller's exact step under held signals."""
        found = self._ctrl_steps.get(dt)
        if found is None:
            from scipy.linalg import expm
            k = self.loop.controller
            nc, p = k.B.shape
            big = np.zeros((nc + p, nc + p))
            big[:nc, :nc] = k.A * dt
            big[:nc, nc:] = k.B * dt
            e = expm(big)
            found = (e[:nc, :nc], e[:nc, nc:])
            if len(self._ctrl_steps) >= 16:
                self._ctrl_steps.pop(next(iter(self._ctrl_steps)))
            self._ctrl_steps[dt] = found
        return found

    def _sampled_step(self, dt, u, found):
        """Return the state after one sampled step, and the wrench held over it."""
        loop, n, big = self.loop, self._n, self._X
        w = loop.Ux @ big + found['Ur']
        c_y, c_v, c_u = self._steps(dt)
        force = loop.modal_input @ w
        force += u[:n]
        new = np.empty_like(big)
        step = c_y * big[:n]
        step += c_v * big[n:2 * n]
        step += c_u * force
        new[:n], new[n:2 * n] = step
        if self._xc.size:
            ad, bd = self._controller_step(dt)
            new[2 * n:] = ad @ big[2 * n:] + bd @ (loop.Yx @ big + found['Yr'])
        return new, w

    def step_input(self, dt, u):
        """
        Advance by ``dt`` seconds with the external input vector ``u`` held over the step.

        ``u`` is an input vector of :meth:`ResponseModel.input_vector` (not checked); the
        loops add their wrench (module docstring). Its products are kept while the same
        array object is passed (the grid integrator's held input): pass a new array for a
        new input, never one changed in place.
        """
        if self.loop.is_open:
            super().step_input(dt, u)
            self._ext = u
            self._adopt(self._x, self._v, self._xc)
            return
        found = self._inputs(u, dt)
        form = self.loop.modal_step() if self.modal and not self.sampled else None
        if form is not None:
            if self._form is not form:      # the coordinates of the state vector
                self._s = form.Winv @ self._X
                self._form = form
            g = found.get('gs')
            if g is None:
                g = found['gs'] = form.step(dt)[2] @ found['r']
            form.advance(self._s, dt, g)
            self._ahead = True
            self._held, self._out, self._feed_ok = None, None, False
        else:
            if self.sampled:
                new, held = self._sampled_step(dt, u, found)
            else:
                phi, g = self._dense(found)
                new = phi @ self._X
                new += g
                held = None
            self._set_big(new, held)
        self._ext = u
        self.time += dt

    # ------------------------------------------------------------------ batch runs

    def run(self, dt, steps, wrenches=None, every=1, poses=True, chunk=256, sink=None):
        """
        Advance ``steps`` steps of ``dt`` under constant wrenches; see ResponseSimulator.run.

        The result equals ``steps`` calls of :meth:`step`. With no loop active this is the
        response simulator's vectorised run.
        """
        if self.loop.is_open:
            result = super().run(dt, steps, wrenches, every, poses, chunk, sink)
            self._ext = self._feed
            self._adopt(self._x, self._v, self._xc)
            return result
        h = checked_dt(dt)
        steps, every, chunk = int(steps), max(1, int(every)), max(1, int(chunk))
        m, loop, n = self.model, self.loop, self._n
        u = m.input_vector(m.wrenches(wrenches))
        found = self._inputs(u, h)
        g_out = loop.input_columns[n:]
        n_loads = m.n_load_rows
        loads_rec = m.recovery.select(0, n_loads).without_acceleration()
        rest_rec = m.recovery.select(n_loads, m.internal_start).without_acceleration()
        peaks, peak_times = np.zeros(n_loads), np.zeros(n_loads)
        internal = InternalPeaks(m)
        kept = []
        t0 = self.time
        done = 0
        big, held = self._X, None
        while done < steps:
            count = min(chunk, steps - done)
            states = np.empty((count, big.size))
            if self.sampled:
                w = np.empty((count, loop.Ux.shape[0]))
                for i in range(count):
                    self._X = big
                    big, w[i] = self._sampled_step(h, u, found)
                    states[i] = big
                held = w[-1]
            else:
                phi, g = self._dense(found)
                for i in range(count):
                    big = phi @ big
                    big += g
                    states[i] = big
                w = states @ loop.Ux.T + found['Ur']
            xs, vs = states[:, :n], states[:, n:2 * n]
            feeds = u[n:] + w @ g_out.T
            index = np.arange(done + 1, done + count + 1)
            times = t0 + h * index
            loads = loads_rec.apply(xs, vs, feeds[:, :n_loads])
            track_peaks(loads, times, peaks, peak_times)
            values = internal.track(xs, vs, times, feeds)
            pick = index % every == 0
            if pick.any():
                rest = (rest_rec.apply(xs[pick], vs[pick], feeds[pick, n_loads:m.internal_start])
                        if poses else None)
                rec = chunk_result(m, times[pick], loads[pick], rest,
                                   (xs[pick], vs[pick]) if poses else None, values[pick])
                if sink is not None:
                    sink(rec)
                else:
                    kept.append(rec)
            done += count
        self.time = t0 + h * steps
        self._ext = u
        self._set_big(big.copy(), held)
        return joined_result(m, kept, peaks, peak_times, poses, internal)
