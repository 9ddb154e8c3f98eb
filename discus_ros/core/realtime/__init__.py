"""
A response on a clock: wrenches at any time, outputs on a grid, live configuration changes.

``realtime_response`` combines the pieces (:class:`RealtimeResponse`); ``time_grid``
steps per period and schedules the outputs (:class:`GridIntegrator`,
:class:`OutputSchedule`); ``wrench_admission`` admits wrench messages and counts those
lost (:class:`WrenchAdmission`); ``live_configuration`` follows docking, undocking and
joint requests (:class:`LiveConfiguration`); ``resynthesis_worker`` builds their models
in a worker process (:class:`ModelWorker`).
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'BEHIND_NS': 'realtime_response',
    'CHANGE_DROP_REASONS': 'live_configuration',
    'Change': 'live_configuration',
    'DEFAULT_MAX_CATCH_UP': 'time_grid',
    'DROP_REASONS': 'wrench_admission',
    'Drop': 'wrench_admission',
    'GridIntegrator': 'time_grid',
    'InputLatency': 'realtime_response',
    'LiveConfiguration': 'live_configuration',
    'ModelWorker': 'resynthesis_worker',
    'Output': 'time_grid',
    'OutputSchedule': 'time_grid',
    'RealtimeResponse': 'realtime_response',
    'SequenceGaps': 'wrench_admission',
    'Stage': 'live_configuration',
    'WrenchAdmission': 'wrench_admission',
    'build_model': 'resynthesis_worker',
    'error_line': 'resynthesis_worker',
    'exact_seconds': 'realtime_response',
    'positive_int': 'time_grid',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
