"""
The table a campaign streams to: ``DIR/runs.csv``, one row per run, and ``DIR/campaign.json``.

``runs.csv`` has a header (:func:`table_columns`: the campaign's columns, with the tracked
modes ``mode_<k>_hz`` and ``mode_<k>_mac`` after the frequencies, every ``/`` of a name, as in
a frame ``Wing/tip``, written ``.``: :func:`safe_columns`) and one row per finished run,
appended (and flushed to the disk) as the runs finish, in the order they finish; numbers are
written with ``repr`` (17 significant digits: they read back to the same float), an empty
cell where a quantity does not exist. When every run is in, the file is rewritten sorted by
run (atomically: a new file renamed over the old one), so the same campaign gives the same
file whatever ran it. ``campaign.json`` describes the campaign (cases, parameters, columns,
the fingerprint of what determines the rows, the nominal modes the runs are tracked against)
and says whether it is complete.

Resuming (:class:`RunTable` with ``resume=True``) refuses a table written by a different
campaign (another fingerprint, other columns; a table of an earlier version, with ``/`` in its
column names or without the tracked-mode columns, is resumed in its own layout, its names
read as the current ones) and verifies every row already in the table
before trusting it (:func:`verify_rows`): its cells parse, its run number is a run of the
campaign and appears once, its case, seed and sampled factors are the ones the campaign
gives that run, and its quantities are finite numbers or empty. A row that fails (a last
line cut short by an interruption, an edited or garbled row) is taken out of the table, its
line appended to ``runs.rejected.csv`` beside it, the reason logged (one line per row, at
most :data:`MAX_PROBLEM_LINES`, then a count), and its run is run again. The files are read
with :func:`discus_ros.core.inputs.yamlio.read_bytes` (a regular file within a size limit: a FIFO
as ``runs.csv`` is refused, never waited on); the limit of ``runs.csv`` is what the campaign's
rows can take (:func:`table_limit`).
"""

import csv
import io
import json
import math
import os

from ..core.errors import InputError, ModelError
from ..core.inputs import check_bytes, max_file_bytes, read_bytes

RUNS = 'runs.csv'
META = 'campaign.json'
#: Where a resume puts the rows it took out of the table.
REJECTED = 'runs.rejected.csv'
#: Row problems logged one per line by a resume (the rest are counted in one line).
MAX_PROBLEM_LINES = 20
#: Columns of tables written by earlier versions, by their current names (besides the ``/``
#: of :func:`safe_columns`): a resume and a report read a table's header through it.
OLD_COLUMN_NAMES = {}


def safe_columns(names):
    """
    Return column names without ``/`` (written ``.``), still distinct.

    A name that another takes once changed (``a/b`` beside ``a.b``) gets ``-2``, ``-3``, ...
    """
    out, taken = [], set(names)
    for name in names:
        safe = name.replace('/', '.')
        if safe != name and safe in taken:
            base, k = safe, 2
            while safe in taken:
                safe, k = f'{base}-{k}', k + 1
        taken.add(safe)
        out.append(safe)
    return out


def mode_columns(count):
    """Return the tracked-mode columns of ``count`` nominal modes."""
    return ([f'mode_{k}_hz' for k in range(1, count + 1)]
            + [f'mode_{k}_mac' for k in range(1, count + 1)])


def table_columns(campaign, tracked=True):
    """
    Return the columns of a campaign's table, in the order of a run's row.

    :attr:`Campaign.columns <discus_ros.campaign.spec.Campaign.columns>` with the tracked
    modes after the frequencies (``tracked``; without, the layout of earlier versions), made
    safe (:func:`safe_columns`).
    """
    cols = list(campaign.columns)
    count = campaign.record.frequencies
    if count and tracked:
        at = cols.index(f'frequency_hz_{count}') + 1
        cols[at:at] = mode_columns(count)
    return safe_columns(cols)


#: Most characters of a number cell (``repr`` of a float: ``-2.2250738585072014e-308``).
NUMBER_CELL = 24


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
        Continue an existing table (else an existing table is refused); its rows are
        verified first (module docstring).
    log : callable, optional
        Called with one line per problem a resume finds in the table.

    Attributes
    ----------
    done : set of int
        The runs in the table.
    rejected : int
        Rows a resume took out of the table (to be run again).

    """

    def __init__(self, directory, campaign, resume=False, log=None):
        self.directory = directory
        self.path = os.path.join(directory, RUNS)
        self.meta_path = os.path.join(directory, META)
        self.campaign = campaign
        self.columns = table_columns(campaign)
        #: The columns of the file (an earlier version's table keeps its own layout).
        self.header = self.columns
        self._pick = None
        self.done = set()
        self.rejected = 0
        self._log = log or (lambda text: None)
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
            meta = json.loads(read_bytes(self.meta_path, limit=META_LIMIT))
        except (ModelError, ValueError) as exc:
            reason = exc.message if isinstance(exc, ModelError) else 'not JSON'
            raise InputError(f'{self.meta_path}: missing or unreadable ({reason}), so '
                             f'{self.path} cannot be resumed') from None
        if not isinstance(meta, dict) or meta.get('fingerprint') != self.campaign.fingerprint:
            raise InputError(f'{self.path} was written by a different campaign (its model, '
                             'seed, samples, dispersions, cases or record differ): give '
                             'another -o')

    def _recover(self):
        """Return the runs of the table's verified rows; take the others out (docstring)."""
        limit = table_limit(self.campaign)
        try:
            size = os.stat(self.path).st_size
        except OSError:
            size = 0
        check_bytes(3 * min(size, limit), f'resuming {self.path} ({size} bytes)',
                    lambda message: InputError(message))
        try:
            data = read_bytes(self.path, limit=limit)
        except ModelError as exc:
            raise InputError(f'{self.path}: cannot be resumed: {exc.message}') from None
        lines = data.split(b'\n')
        header = _current_names(_header(lines[0], self.path))
        if header != self.columns:
            if header != table_columns(self.campaign, tracked=False):
                raise InputError(f'{self.path}: its columns are not those of this campaign '
                                 '(give another -o)')
            self.header = header
            at = {name: k for k, name in enumerate(self.columns)}
            self._pick = [at[name] for name in header]
        good, bad, runs = verify_rows(self.campaign, header, lines[1:])
        if bad:
            self._reject(lines[0], good, bad)
        return runs

    def _reject(self, header_line, good, bad):
        """Rewrite the table without the rows ``bad``; keep them in runs.rejected.csv; log."""
        for k, (number, reason, _) in enumerate(bad):
            if k == MAX_PROBLEM_LINES:
                self._log(f'{self.path}: {len(bad) - k} more rows taken out (all in '
                          f'{REJECTED})')
                break
            self._log(f'{self.path}: line {number}: {reason}')
        rejected = os.path.join(self.directory, REJECTED)
        with open(rejected, 'ab') as handle:
            for _, _, line in bad:
                if line:
                    handle.write(line + b'\n')
        tmp = self.path + '.tmp'
        with open(tmp, 'wb') as handle:
            handle.write(header_line + b'\n')
            for line in good:
                handle.write(line + b'\n')
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, self.path)
        self.rejected = len(bad)

    def _write_meta(self, complete):
        meta = self.campaign.describe()
        meta['columns'] = list(self.header)
        if self._pick is None and self.campaign.record.frequencies:
            from .stats import CLUSTER_GAP, MAC_THRESHOLD, nominal_modes
            meta['nominal_modes'] = nominal_modes(self.campaign).describe()
            meta['mac_threshold'] = MAC_THRESHOLD
            meta['cluster_gap'] = CLUSTER_GAP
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
            if self._pick is not None:
                row = [row[k] for k in self._pick]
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
            header, rows = read_rows(self.path, table_limit(self.campaign))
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


def read_rows(path, limit=None):
    """
    Return (header, rows) of a table (rows: lists of cell texts).

    Read by :func:`~discus_ros.core.inputs.yamlio.read_bytes` (a regular file, within ``limit``).

    Raises
    ------
    ModelError
        The file cannot be read, is not text, or a row has the wrong number of cells.

    """
    data = read_bytes(path, limit=limit)
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        line = data.count(b'\n', 0, exc.start) + 1
        raise ModelError(f'line {line}: not text (binary data?)', path) from None
    if '\0' in text:
        raise ModelError(f'line {text.count(chr(10), 0, text.index(chr(0))) + 1}: not text '
                         '(a NUL byte)', path)
    try:
        table = list(csv.reader(io.StringIO(text, newline='')))
    except csv.Error as exc:
        raise ModelError(f'not a CSV table ({exc})', path) from None
    if not table:
        raise ModelError('empty table (no header)', path)
    header, rows = _current_names(table[0]), table[1:]
    for k, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise ModelError(f'line {k}: {len(row)} cells, the header has {len(header)}', path)
    return header, rows


#: Size limit of campaign.json (a description, a few kB per case).
META_LIMIT = 64 * 2 ** 20


def table_limit(campaign):
    """
    Return the size limit of a campaign's ``runs.csv``: what its rows can take, twice.

    A row is at most its run number, its case name (quoted), its seed and one number cell
    (:data:`NUMBER_CELL` characters) per other column, with the separators; never below the
    default file limit (:func:`~discus_ros.core.inputs.yamlio.max_file_bytes`).
    """
    columns = table_columns(campaign)
    header = sum(2 * len(c) + 3 for c in columns)
    case = max((2 * len(c.name) + 2 for c in campaign.cases), default=2)
    row = 20 + case + 21 + (NUMBER_CELL + 1) * (len(columns) - 3) + 1
    return max(max_file_bytes(), header + 2 * campaign.total_runs * row)


def _current_names(header):
    """Return a table's header with its old column names read as the current ones."""
    return safe_columns([OLD_COLUMN_NAMES.get(name, name) for name in header])


def _header(line, path):
    """Return the header cells of a table's first line (InputError: not a header)."""
    try:
        return next(csv.reader([line.decode('utf-8')]))
    except (UnicodeDecodeError, csv.Error, StopIteration):
        raise InputError(f'{path}: its first line is not a header of columns, so it cannot be '
                         'resumed (give another -o)') from None


def verify_rows(campaign, header, lines):
    """
    Verify the rows of a campaign's table against the campaign; return what holds.

    Parameters
    ----------
    campaign : Campaign
        The campaign the table belongs to.
    header : list of str
        The table's columns (current names).
    lines : list of bytes
        Its lines after the header, without their line breaks (a last empty one is the end
        of the file; a last one without a line break was cut short).

    Returns
    -------
    good : list of bytes
        The lines of the rows that hold, in table order.
    bad : list of (int, str, bytes)
        The others: file line number, the reason, the line.
    runs : set of int
        The runs of the good rows.

    """
    from .sampling import run_seed, sample_factors

    columns = _current_names(header)
    at = {name: k for k, name in enumerate(columns)}
    factors = safe_columns(campaign.columns)[3:3 + len(campaign.dispersions)]
    factor_cols = [at[name] for name in factors]
    fixed = {at['run'], at['case'], at['seed']} | set(factor_cols)
    quantity_cols = [k for k in range(len(columns)) if k not in fixed]
    total = campaign.total_runs
    good, bad, first = [], [], {}
    cut = bool(lines) and lines[-1] != b''
    body = lines if cut else lines[:-1]
    for number, line in enumerate(body, start=2):
        if cut and number == len(body) + 1:
            bad.append((number, 'cut short (no line break: an interruption); taken out', line))
            continue
        found = _row_problem(line, columns, at, factor_cols, quantity_cols, total, campaign,
                             run_seed, sample_factors)
        if isinstance(found, tuple):
            reason, run = found
            again = f', run {run} runs again' if run is not None else ''
            bad.append((number, f'{reason}; taken out{again}', line))
            continue
        run = found
        if run in first:
            k, earlier = first[run]
            if earlier == line:
                bad.append((number, f'run {run} again, the same row as line {k}: kept once',
                            line))
            else:
                bad.append((number, f'run {run} again, with other values than line {k}: both '
                                    f'taken out, run {run} runs again', line))
                first[run] = (k, None)        # neither row is trusted: the run runs again
            continue
        first[run] = (number, line)
        good.append((number, line, run))
    distrusted = {run for run, (_, line) in first.items() if line is None}
    for number, line, run in good:
        if run in distrusted:
            bad.append((number, f'run {run} is in the table again with other values: taken '
                                f'out, run {run} runs again', line))
    bad.sort(key=lambda item: item[0])
    kept = [(line, run) for _, line, run in good if run not in distrusted]
    return [line for line, _ in kept], bad, {run for _, run in kept}


def _row_problem(line, columns, at, factor_cols, quantity_cols, total, campaign, run_seed,
                 sample_factors):
    """Return the run of a row that holds, else (reason, its run or None)."""
    if not line.strip():
        return 'an empty line', None
    try:
        text = line.decode('utf-8')
    except UnicodeDecodeError:
        return 'not text (binary data)', None
    if '\0' in text:
        return 'not text (a NUL byte)', None
    try:
        cells = next(csv.reader([text]))
    except (csv.Error, StopIteration):
        return 'not a row of CSV cells', None
    if len(cells) != len(columns):
        return f'{len(cells)} cells, the header has {len(columns)}', None
    run_text = cells[at['run']]
    if not run_text.isdigit() or not run_text.isascii():
        return f'run {_shown(run_text)} is not a run number (a whole number >= 0)', None
    run = int(run_text)
    if run >= total:
        return f'run {run} is not a run of this campaign (0 to {total - 1})', None
    case = campaign.cases[campaign.case_of(run)].name
    if cells[at['case']] != case:
        return (f'case {_shown(cells[at["case"]])} is not the case of run {run} '
                f'({_shown(case)})', run)
    seed = run_seed(campaign.seed, run)
    if cells[at['seed']] != str(seed):
        return f'seed {_shown(cells[at["seed"]])} is not the seed of run {run} ({seed})', run
    if factor_cols:
        for d, k, value in zip(campaign.dispersions, factor_cols,
                               sample_factors(campaign.dispersions, seed)):
            if _number(cells[k]) != value:
                return (f'{d.parameter} {_shown(cells[k])} is not the factor sampled for run '
                        f'{run} ({value!r})', run)
    for k in quantity_cols:
        cell = cells[k]
        if cell != '' and _number(cell) is None:
            return f'{columns[k]} {_shown(cell)} is not a finite number', run
    return run


def _number(text):
    """Return a finite number cell as a float, else None."""
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _shown(text, width=40):
    """Return a cell for a message: quoted, at most ``width`` characters."""
    text = text if len(text) <= width else text[:width - 3] + '...'
    return repr(text)


def read_table(directory):
    """
    Read a campaign's output directory; return (meta, header, rows).

    Raises
    ------
    ModelError
        No campaign there, or an unreadable table.

    """
    meta_path = os.path.join(directory, META)
    if not os.path.lexists(meta_path):
        raise ModelError(f'no campaign here (no {META}; run discus campaign SPEC.yaml -o '
                         'DIR first)', directory)
    try:
        meta = json.loads(read_bytes(meta_path, limit=META_LIMIT))
    except ValueError as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(f'not JSON: {str(exc)[:120]}', meta_path) from None
    if not isinstance(meta, dict):
        raise ModelError('not a campaign description (not a JSON object)', meta_path)
    runs = os.path.join(directory, RUNS)
    total = meta.get('total_runs')
    limit = None
    if isinstance(total, int) and not isinstance(total, bool) and total > 0:
        columns = meta.get('columns') if isinstance(meta.get('columns'), list) else []
        limit = max(max_file_bytes(), 2 * total * (64 + 256 + (NUMBER_CELL + 1) * len(columns)))
    header, rows = read_rows(runs, limit)
    return meta, header, rows
