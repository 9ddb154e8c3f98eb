"""
The table a campaign streams to: ``DIR/runs.csv``, one row per run, and ``DIR/campaign.json``.

``runs.csv`` has a header (:attr:`Campaign.columns <discus_ros.campaign.spec.Campaign.columns>`)
and one row per finished run, appended (and flushed to the disk) as the runs finish, in the
order they finish; numbers are written with ``repr`` (17 significant digits: they read back
to the same float), an empty cell where a quantity does not exist. When every run is in, the
file is rewritten sorted by run (atomically: a new file renamed over the old one), so the
same campaign gives the same file whatever ran it. ``campaign.json`` describes the campaign
(cases, parameters, columns, the fingerprint of what determines the rows) and says whether it
is complete.

Resuming (:class:`RunTable` with ``resume=True``) reads the runs already in the table (a last
line cut short by an interruption is dropped) and refuses a table written by a different
campaign (another fingerprint).
"""

import csv
import json
import os

from ..core.errors import InputError, ModelError

RUNS = 'runs.csv'
META = 'campaign.json'


def format_value(value):
    """Return the text of a cell (``repr`` of floats, empty for None)."""
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value)
    return str(value)


class RunTable:
    """
    ``runs.csv`` of a campaign, open for appending rows.

    Parameters
    ----------
    directory : str
        The output directory (created if needed).
    campaign : Campaign
        The campaign the rows belong to.
    resume : bool
        Continue an existing table (else an existing table is refused).

    Attributes
    ----------
    done : set of int
        The runs in the table.

    """

    def __init__(self, directory, campaign, resume=False):
        self.directory = directory
        self.path = os.path.join(directory, RUNS)
        self.meta_path = os.path.join(directory, META)
        self.campaign = campaign
        self.columns = campaign.columns
        self.done = set()
        try:
            os.makedirs(directory, exist_ok=True)
        except OSError as exc:
            raise InputError(f'{directory}: cannot create the output directory: '
                             f'{exc.strerror}') from None
        if os.path.exists(self.path):
            if not resume:
                raise InputError(f'{self.path} exists: continue that campaign with --resume, '
                                 'or give another -o')
            self._check_meta()
            self.done = self._recover()
        else:
            with open(self.path, 'w', newline='') as handle:
                csv.writer(handle, lineterminator='\n').writerow(self.columns)
            self._write_meta(False)
        self._handle = open(self.path, 'a', newline='')
        self._writer = csv.writer(self._handle, lineterminator='\n')

    def _check_meta(self):
        try:
            with open(self.meta_path) as handle:
                meta = json.load(handle)
        except (OSError, ValueError):
            raise InputError(f'{self.meta_path}: missing or unreadable, so {self.path} cannot '
                             'be resumed') from None
        if meta.get('fingerprint') != self.campaign.fingerprint:
            raise InputError(f'{self.path} was written by a different campaign (its model, '
                             'seed, samples, dispersions, cases or record differ): give '
                             'another -o')

    def _recover(self):
        """Return the runs in the table; cut a last line left incomplete by an interruption."""
        with open(self.path, 'rb') as handle:
            data = handle.read()
        end = data.rfind(b'\n') + 1
        if end < len(data):
            with open(self.path, 'r+b') as handle:
                handle.truncate(end)
        header, rows = read_rows(self.path)
        if header != self.columns:
            raise InputError(f'{self.path}: its columns are not those of this campaign')
        return {int(row[0]) for row in rows}

    def _write_meta(self, complete):
        meta = self.campaign.describe()
        meta['complete'] = complete
        tmp = self.meta_path + '.tmp'
        with open(tmp, 'w') as handle:
            json.dump(meta, handle, indent=1)
            handle.write('\n')
        os.replace(tmp, self.meta_path)

    def write(self, rows):
        """Append finished runs' rows (a run already in the table is not written again)."""
        fresh = [row for row in rows if row[0] not in self.done]
        for row in fresh:
            self._writer.writerow([format_value(v) for v in row])
            self.done.add(row[0])
        self._handle.flush()
        os.fsync(self._handle.fileno())
        return len(fresh)

    def close(self):
        """Close the table; when every run is in, sort it by run; return whether complete."""
        self._handle.close()
        complete = self.done >= set(range(self.campaign.total_runs))
        if complete:
            header, rows = read_rows(self.path)
            unique = {}
            for row in rows:
                unique.setdefault(int(row[0]), row)
            tmp = self.path + '.tmp'
            with open(tmp, 'w', newline='') as handle:
                writer = csv.writer(handle, lineterminator='\n')
                writer.writerow(header)
                writer.writerows(unique[k] for k in sorted(unique))
            os.replace(tmp, self.path)
            self._write_meta(True)
        return complete


def read_rows(path):
    """
    Return (header, rows) of a table (rows: lists of cell texts).

    Raises
    ------
    ModelError
        The file cannot be read, or a row has the wrong number of cells.

    """
    try:
        with open(path, newline='') as handle:
            table = list(csv.reader(handle))
    except OSError as exc:
        raise ModelError(f'cannot read file: {exc.strerror}', path) from None
    if not table:
        raise ModelError('empty table (no header)', path)
    header, rows = table[0], table[1:]
    for k, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise ModelError(f'line {k}: {len(row)} cells, the header has {len(header)}', path)
    return header, rows


def read_table(directory):
    """
    Read a campaign's output directory; return (meta, header, rows).

    Raises
    ------
    ModelError
        No campaign there, or an unreadable table.

    """
    meta_path = os.path.join(directory, META)
    try:
        with open(meta_path) as handle:
            meta = json.load(handle)
    except OSError:
        raise ModelError(f'no campaign here (no {META}; run discus campaign SPEC.yaml -o '
                         'DIR first)', directory) from None
    except ValueError as exc:
        raise ModelError(f'not JSON: {exc}', meta_path) from None
    header, rows = read_rows(os.path.join(directory, RUNS))
    return meta, header, rows
