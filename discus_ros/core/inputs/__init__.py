"""
Inputs at the ground floor: files read safely, values checked, packaged resources, memory.

``yamlio`` is the one reader of every file (regular files only, a size limit, YAML 1.2
numbers); ``schema`` checks numbers, vectors, matrices and names with one-line errors
naming the file, the component and the field; ``resources`` finds the packaged config
files; ``memory`` is the machine's side of the memory guard (what is available, the byte
checks before an allocation).
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'AXES': 'schema',
    'CommandLine': 'schema',
    'DEFAULT_MAX_FILE_BYTES': 'yamlio',
    'FREE_KEYS': 'schema',
    'Location': 'schema',
    'NAME_PATTERN': 'schema',
    'available_memory_bytes': 'memory',
    'check_bytes': 'memory',
    'check_file': 'yamlio',
    'check_keys': 'schema',
    'collection_paused': 'yamlio',
    'config_file': 'resources',
    'default_model_path': 'resources',
    'dump': 'yamlio',
    'format_bytes': 'memory',
    'integer': 'schema',
    'load_yaml': 'yamlio',
    'max_file_bytes': 'yamlio',
    'number': 'schema',
    'parse_count': 'schema',
    'parse_number': 'schema',
    'parse_yaml': 'yamlio',
    'read_bytes': 'yamlio',
    'vector': 'schema',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
