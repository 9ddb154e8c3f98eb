"""
Every file is read with a size limit, and only if it is a regular file.

``model_file=/dev/zero`` used to grow a node by 350 MB/s and a FIFO wedged it; both are now
refused before a byte is read, with one line naming the file (``discus`` exits 2).
"""

import os
import subprocess
import sys
import threading

from discus_ros.core.errors import ModelError
from discus_ros.core.inputs import DEFAULT_MAX_FILE_BYTES, load_yaml, max_file_bytes, read_bytes
from discus_ros.core.model import load_model
import pytest
from response_reference import EXAMPLE


def test_dev_zero_is_refused_before_reading():
    with pytest.raises(ModelError,
                       match=r'^/dev/zero: not a regular file \(a character device\)$'):
        load_model('/dev/zero')


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / 'model.yaml'
    os.mkfifo(fifo)
    done = {}

    def read():
        try:
            load_model(str(fifo))
        except ModelError as exc:
            done['error'] = str(exc)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    thread.join(5.0)
    assert not thread.is_alive(), 'reading a FIFO blocked'
    assert done['error'] == f'{fifo}: not a regular file (a FIFO (named pipe))'


def test_directory_is_refused(tmp_path):
    with pytest.raises(ModelError, match=r'not a regular file \(a directory\)'):
        load_yaml(tmp_path)


def test_size_limit_default_and_environment(tmp_path, monkeypatch):
    assert max_file_bytes() == DEFAULT_MAX_FILE_BYTES == 256 * 2 ** 20
    big = tmp_path / 'big.yaml'
    big.write_bytes(b'name: x\n' + b'# padding\n' * 200000)          # about 2 MiB
    monkeypatch.setenv('DISCUS_MAX_FILE_MB', '1')
    assert max_file_bytes() == 2 ** 20
    with pytest.raises(ModelError, match=r'file of 1\.9 MiB is larger than the limit of 1\.0 '
                                         r'MiB \(DISCUS_MAX_FILE_MB\)'):
        load_yaml(big)
    monkeypatch.setenv('DISCUS_MAX_FILE_MB', 'nonsense')
    assert max_file_bytes() == DEFAULT_MAX_FILE_BYTES
    assert read_bytes(big, limit=10 ** 7).startswith(b'name: x')
    assert load_model(EXAMPLE).name == 'Example station'


@pytest.mark.parametrize('path', ['/dev/zero', 'fifo'])
def test_cli_refuses_in_one_line_fast(path, tmp_path):
    if path == 'fifo':
        path = str(tmp_path / 'pipe.yaml')
        os.mkfifo(path)
    proc = subprocess.run([sys.executable, '-m', 'discus_ros.cli', 'modes', path],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'not a regular file' in lines[0] and path in lines[0], lines


def test_check_file_without_opening(tmp_path):
    from discus_ros.core.inputs import check_file
    check_file(EXAMPLE)
    fifo = tmp_path / 'pipe.yaml'
    os.mkfifo(fifo)
    with pytest.raises(ModelError, match=r'not a regular file \(a FIFO'):
        check_file(fifo)                 # returns at once: a FIFO is never opened
    with pytest.raises(ModelError, match='cannot read file: No such file'):
        check_file(tmp_path / 'none.yaml')
    with pytest.raises(ModelError, match='larger than the limit'):
        check_file(EXAMPLE, limit=10)
