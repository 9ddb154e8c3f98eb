"""
``discus plant``: export the flexible plant (A, B, C, D and the signal names) for control design.

The file format follows the suffix of ``-o FILE``:

* ``.npz`` (numpy): arrays ``A``, ``B``, ``C``, ``D``, ``state_names``,
  ``input_names``, ``output_names``, ``dt`` (0 for the continuous plant, as
  python-control has it), the modal form (``mode_names``,
  ``mode_descriptions``, ``frequencies_hz``, ``damping_ratios``, ``damping``,
  ``modal_input``, ``modal_output_displacement``, ``modal_output_velocity``)
  and ``model``, ``pose_reference``, ``inertial_poses``;
* ``.mat`` (MATLAB, :func:`scipy.io.savemat`): the same variables, names as
  cell arrays of strings;
* ``.json``: the same, ``dt`` null for the continuous plant.

``--closed-loop``: the plant with the model's ``control:`` loops closed
(:func:`discus_ros.core.control.closed_loop_plant`), from the disturbance inputs to the
outputs; its states are the open-loop plant's, then the controller's (``<loop>.<state>``),
and the files hold ``A``, ``B``, ``C``, ``D``, the names, ``dt``, ``model`` and
``closed_loop`` (the loops closed).

``--input P`` alone is all six wrench components at P (``fx fy fz mx my mz``),
``--output load:S1`` all six load components on S1; a suffix picks some
(``--input OWS:mx``, ``--output pose:ATM:rx,ry``). Signals, conventions and
equations: :mod:`discus_ros.core.plant` and docs/plant.md.
"""

import os

from discus_ros.commands.common import (add_configuration_options, add_model_argument,
                                        add_response_model_options, configured,
                                        count, load, number, wrote)

#: Output file formats by suffix.
FORMATS = ('.npz', '.mat', '.json')


def add_plant_options(parser, scenario_state=True):
    """
    Add the signal and model options shared by ``discus plant``, ``bode`` and ``random``.

    ``scenario_state=False`` leaves ``--scenario``/``--at`` out (a command whose own
    ``--scenario`` is an input).
    """
    add_model_argument(parser)
    parser.add_argument('--input', action='append', default=[], metavar='FRAME[:COMPONENTS]',
                        help='wrench input at a frame (module, <appendage>/<node>, load point); '
                             'all six components, or some of fx,fy,fz,mx,my,mz (repeatable)')
    parser.add_argument('--output', action='append', default=[],
                        metavar='KIND:NAME[:COMPONENTS]',
                        help='output (repeatable): load:CHILD (fx..mz), pose:FRAME (x,y,z,rx,'
                             'ry,rz), velocity:FRAME (vx..wz), acceleration:FRAME (ax..alpha_z)')
    add_response_model_options(parser, plant=True)
    parser.add_argument('--max-frequency', metavar='HZ',
                        help='retain only elastic modes up to this frequency (Hz)')
    parser.add_argument('--flex-only', action='store_true',
                        help='remove the 6 rigid-body modes (poses then relative to '
                             '--pose-reference); default: kept, poses inertial')
    add_configuration_options(parser, 'the plant', scenario_state=scenario_state)


def add_arguments(parser):
    """Add the arguments of ``discus plant``."""
    add_plant_options(parser)
    parser.add_argument('--discrete', metavar='DT',
                        help='export the exact zero-order-hold discrete plant of sample time '
                             "DT (s, at most 1e6), the integrator's own")
    parser.add_argument('-o', '--output-file', required=True, metavar='FILE',
                        help='output file: .npz, .mat (MATLAB) or .json')
    parser.add_argument('--closed-loop', action='store_true',
                        help="close the model's control loops: disturbance inputs to outputs "
                             '(docs/control.md)')


def build_plant(args, dt=None):
    """Return the :class:`~discus_ros.core.plant.Plant` the options of ``args`` ask for."""
    from discus_ros.core.errors import InputError
    from discus_ros.core.plant import plant
    if not args.input:
        raise InputError('give at least one --input FRAME[:COMPONENTS]')
    if not args.output:
        raise InputError('give at least one --output KIND:NAME[:COMPONENTS]')
    options = {
        'max_modes': None if args.modes is None else count(args.modes, '--modes', lo=0),
        'max_frequency_hz': None if args.max_frequency is None else number(
            args.max_frequency, '--max-frequency', positive=True),
        'damping_ratio': None if args.damping is None else number(
            args.damping, '--damping', nonnegative=True),
    }
    station = configured(load(args), args, label=True)
    if getattr(args, 'closed_loop', False):
        return _closed_loop_plant(args, station, options, dt)
    return plant(station, args.input, args.output, rigid_body=not args.flex_only,
                 pose_reference=args.pose_reference,
                 residual_correction=not args.no_residual, dt=dt, **options)


def _closed_loop_plant(args, station, options, dt):
    """Return the ClosedLoopPlant of ``--closed-loop`` (the loops need the rigid-body modes)."""
    import numpy as np

    from discus_ros.core.control import closed_loop_plant
    from discus_ros.core.errors import InputError
    from discus_ros.core.response import ResponseModel
    if args.flex_only:
        raise InputError('--closed-loop with --flex-only: the loops act on the rigid-body '
                         'motion too (leave --flex-only out)')
    if not station.control:
        raise InputError(f'--closed-loop: {station.source}: the model has no control loops '
                         '(docs/model-format.md, "Control")')
    rm = ResponseModel(station, recovery_dtype=np.float64, pose_reference=args.pose_reference,
                       residual_correction=not args.no_residual, **options)
    return closed_loop_plant(rm, args.input, args.output, dt=dt)


def _arrays(p):
    """Return the exported variables of a plant as numpy values."""
    import numpy as np
    if not hasattr(p, 'modal_input'):            # a closed-loop plant: no modal form
        doc = {'A': p.A, 'B': p.B, 'C': p.C, 'D': p.D,
               'dt': np.float64(0.0 if p.dt is None else p.dt)}
        names = {'state_names': p.state_names, 'input_names': p.input_names,
                 'output_names': p.output_names, 'closed_loop': p.loops}
        return doc, names
    doc = {
        'A': p.A, 'B': p.B, 'C': p.C, 'D': p.D,
        'dt': np.float64(0.0 if p.dt is None else p.dt),
        'frequencies_hz': p.frequencies_hz, 'damping_ratios': p.damping_ratios,
        'damping': p.damping, 'modal_input': p.modal_input,
        'modal_output_displacement': p.modal_output_displacement,
        'modal_output_velocity': p.modal_output_velocity,
        'inertial_poses': np.bool_(p.inertial_poses),
    }
    names = {'state_names': p.state_names, 'input_names': p.input_names,
             'output_names': p.output_names, 'mode_names': p.mode_names,
             'mode_descriptions': p.mode_descriptions}
    return doc, names


def write_plant(p, path):
    """Write plant ``p`` to ``path`` (.npz, .mat or .json: the module docstring)."""
    import json

    import numpy as np

    from discus_ros.core.errors import InputError
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        raise InputError(f'{path}: unsupported format {suffix or "(none)"!r} '
                         '(use .npz, .mat or .json)')
    try:
        if suffix == '.json':
            with open(path, 'w') as fh:
                json.dump(p.to_dict(), fh, allow_nan=False)
                fh.write('\n')
            return path
        doc, names = _arrays(p)
        extra = {} if not hasattr(p, 'pose_reference') else {
            'pose_reference': p.pose_reference}
        if suffix == '.npz':
            with open(path, 'wb') as fh:
                np.savez(fh, model=np.str_(p.station_name),
                         **{k: np.str_(v) for k, v in extra.items()},
                         **doc, **{k: np.array(v, dtype=str) for k, v in names.items()})
        else:
            from scipy.io import savemat
            cells = {}
            for k, v in names.items():
                cell = np.empty((len(v), 1), dtype=object)    # a column cell array of strings
                cell[:, 0] = list(v)
                cells[k] = cell
            savemat(path, {'model': p.station_name, **extra, **doc, **cells}, oned_as='column')
    except OSError as exc:
        raise InputError(f'{path}: cannot write: {exc.strerror or exc}') from None
    return path


#: Longest sample time of ``--discrete`` (s): a controller sampling slower than every 11
#: days is a typo (and the zero-frequency terms of B grow as dt^2, 1e12 here).
MAX_SAMPLE_TIME_S = 1e6


def run(args):
    """Run ``discus plant``."""
    from discus_ros.core.errors import InputError
    dt = None if args.discrete is None else number(args.discrete, '--discrete', positive=True)
    if dt is not None and dt > MAX_SAMPLE_TIME_S:
        raise InputError(f'--discrete {args.discrete}: a sample time of at most '
                         f'{MAX_SAMPLE_TIME_S:g} s')
    p = build_plant(args, dt)
    write_plant(p, args.output_file)
    kind = 'continuous' if p.dt is None else f'discrete, dt = {p.dt:g} s'
    if not hasattr(p, 'modal_input'):
        print(f'{p.station_name}: {len(p.state_names)} states (loops closed: '
              f'{", ".join(p.loops)}), {len(p.input_names)} inputs, {len(p.output_names)} '
              f'outputs, {kind} -> {args.output_file}')
        return 0
    elastic = p.mode_count - p.rigid_body_modes
    print(f'{p.station_name}: {len(p.state_names)} states ({p.rigid_body_modes} zero-frequency '
          f'and {elastic} elastic modes), {len(p.input_names)} inputs, '
          f'{len(p.output_names)} outputs, {kind} -> {args.output_file}')
    wrote(args.output_file)
    return 0
