"""
Campaigns: dispersed runs of a station over a set of cases, on one machine or a Dask cluster.

A campaign file (:mod:`~discus_ros.campaign.spec`, docs/campaigns.md) names the model, the
dispersed parameters (the scale factors of ``discus calibrate``, each with a distribution),
the cases (scenarios, or a grid over their parameters), the samples per case and what to
record. The pieces, one module each, none of them importing ROS:

* :mod:`~discus_ros.campaign.spec` -- the file format, checked in one place (one-line errors
  naming the file and the field); :mod:`~discus_ros.campaign.record` -- its ``record:``
  mapping, what each run records;
* :mod:`~discus_ros.campaign.sampling` -- the seed of each run and its sampled factors;
* :mod:`~discus_ros.campaign.runner` -- one run: disperse the model, solve its frequencies,
  run the case's scenario, return a row of the table;
* :mod:`~discus_ros.campaign.table` -- the table ``runs.csv`` a campaign streams to, and
  resuming it;
* :mod:`~discus_ros.campaign.execution` -- the runs in one loop or on Dask (``distributed``
  is imported only there, only when used);
* :mod:`~discus_ros.campaign.stats` -- moments, the distribution-free upper bound from
  order statistics, rank correlations;
* :mod:`~discus_ros.campaign.report` -- pictures (matplotlib, imported lazily) and a Markdown
  summary.
"""
