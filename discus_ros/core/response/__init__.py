"""
Forced response: the modal model, its exact stepping, recovered outputs, configurations.

``model`` is :class:`ResponseModel` (modes, damping, wrench inputs, output maps);
``simulator`` steps it (:class:`ResponseSimulator`) with ``discretisation``'s exact
zero-order hold; ``damping`` the modal damping; ``recovery`` and ``frame_maps`` the
interface loads and frame motions recovered from the state; ``configuration`` docked
vehicles and articulated appendages, and the state carried over a change.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'AppliedWrench': 'model',
    'Configuration': 'configuration',
    'ConfigurationCache': 'configuration',
    'DEFAULT_ARTICULATION_STEP': 'configuration',
    'DEFAULT_DAMPING_RATIO': 'damping',
    'FLOAT64_RECOVERY_LIMIT': 'recovery',
    'MAX_ARTICULATION_RATE': 'configuration',
    'MAX_ARTICULATION_SUBSTEPS': 'configuration',
    'MAX_FORCE_N': 'model',
    'MAX_JOINT_POSITION': 'configuration',
    'INTERNAL_LOAD_UNITS': 'recovery',
    'InternalPeaks': 'simulator',
    'MAX_TORQUE_NM': 'model',
    'POSE_REFERENCES': 'recovery',
    'Recovery': 'recovery',
    'RecoveryBlock': 'recovery',
    'ResponseModel': 'model',
    'ResponseSimulator': 'simulator',
    'RunResult': 'simulator',
    'STATE_LIMIT': 'simulator',
    'angle_difference': 'configuration',
    'articulation_coupling': 'configuration',
    'build_recovery': 'recovery',
    'carry_state': 'configuration',
    'checked_dt': 'simulator',
    'chunk_result': 'simulator',
    'configured_station': 'configuration',
    'initial_configuration': 'configuration',
    'interface_load_maps': 'recovery',
    'internal_load_map': 'recovery',
    'internal_load_names': 'recovery',
    'joined_result': 'simulator',
    'modal_damping': 'damping',
    'modal_damping_ratios': 'damping',
    'residual_flexibility': 'recovery',
    'slew_impulse': 'configuration',
    'station_frames': 'frame_maps',
    'step_table': 'discretisation',
    'substep_count': 'configuration',
    'track_peaks': 'simulator',
    'wrap_angle': 'configuration',
    'zoh_discretise': 'discretisation',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
