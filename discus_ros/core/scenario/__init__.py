"""
Scenarios: a timeline of loads and configuration changes in simulated time.

``file`` reads and checks a scenario file (:func:`load_scenario`); ``run`` runs it
(:func:`run_scenario`, the state carried over each change).
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'Event': 'file',
    'MAX_HISTORY_SAMPLES': 'file',
    'Scenario': 'file',
    'ScenarioResult': 'run',
    'check_against': 'file',
    'check_articulations': 'run',
    'check_run_memory': 'file',
    'configuration_at': 'run',
    'history_value': 'run',
    'load_document': 'file',
    'load_scenario': 'file',
    'read_history': 'file',
    'run_memory_bytes': 'file',
    'run_scenario': 'run',
    'scenario_from_dict': 'file',
    'sink_state_of': 'run',
    'vehicles_in_order': 'run',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
