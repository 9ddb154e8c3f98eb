"""
An interactive view of a station: one self-contained HTML page, drawn in 3D by plotly.

The page shows the station with the bodies of the mode pictures (:mod:`discus_ros.scene`),
a selector of every elastic mode (number, frequency with 4 significant digits, description),
the selected mode animated over a cycle, and a recorded run's deformation replayed.

* :mod:`~discus_ros.view.replay` -- :func:`read_replay`: the generalised coordinates fitted,
  sample by sample, to the poses a ``discus simulate --csv`` file, bag or ``--json``
  document recorded (:class:`Replay`);
* :mod:`~discus_ros.view.document` -- :func:`view_document`: the page's data (geometry,
  modes, replay) as one JSON-ready document, embedded in the page as
  ``<script type="application/json" id="discus-data">``;
* :mod:`~discus_ros.view.page` -- :func:`page_html` / :func:`write_page`: the HTML page,
  plotly.js inline (no network when it is opened; plotly imported when a page is made);
  :func:`read_page_data` reads the embedded document back.

``discus view`` writes the page (docs/view.md).
"""

from .document import decode, encode, frequency_label, view_document
from .page import page_html, read_page_data, require_plotly, write_page
from .replay import fit_coordinates, read_replay, Replay

__all__ = ['Replay', 'decode', 'encode', 'fit_coordinates', 'frequency_label', 'page_html',
           'read_page_data', 'read_replay', 'require_plotly', 'view_document',
           'write_page']
