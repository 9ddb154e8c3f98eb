"""Every file a command writes is named on a ``wrote PATH`` line (stderr beside ``--json``)."""

import json

from conftest import EXAMPLE_MODEL
from discus_ros.cli import main as cli_main


def test_simulate_csv_and_bag_are_named(tmp_path, capsys):
    csv, bag = tmp_path / 'run.csv', tmp_path / 'run_bag'
    args = ['simulate', EXAMPLE_MODEL, '--wrench', 'Core=100,0,0,0,0,0', '--duration', '0.2',
            '--dt', '0.1', '--csv', str(csv), '--bag', str(bag)]
    assert cli_main(args) == 0
    out = capsys.readouterr().out.strip().split('\n')
    assert out[-2:] == [f'wrote {csv} (2 rows, every 1 step, streamed)',
                        f'wrote {bag} (2 samples, streamed)']
    assert csv.is_file() and (bag / 'metadata.yaml').is_file()
    # With --json the document stays alone on stdout; the lines go to stderr.
    assert cli_main(args + ['--json', '--overwrite']) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)['time'] == 0.2
    assert [line.split(' (')[0] for line in captured.err.strip().split('\n')] == [
        f'wrote {csv}', f'wrote {bag}']


def test_plant_file_is_named(tmp_path, capsys):
    out = tmp_path / 'p.json'
    assert cli_main(['plant', EXAMPLE_MODEL, '--input', 'Core:fx', '--output', 'load:Lab:fx',
                     '-o', str(out)]) == 0
    assert capsys.readouterr().out.strip().split('\n')[-1] == f'wrote {out}'
    assert json.loads(out.read_text())['input_names'] == ['Core.fx']
