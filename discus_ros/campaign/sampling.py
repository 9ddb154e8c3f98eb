r"""
The seed of each run and its sampled scale factors.

Runs are numbered ``i = 0 .. cases * samples - 1``, case by case (run ``i`` is sample
``i mod samples`` of case ``i // samples``). Run *i*'s seed is

.. math:: \mathrm{seed}_i = \mathtt{SeedSequence}(\mathrm{seed},\ \mathtt{spawn\_key}=(i,))
          .\mathtt{generate\_state}(1, \mathtt{uint64})[0],

the first 64-bit word of the *i*-th child of the campaign's ``SeedSequence`` (the same
sequence as ``np.random.SeedSequence(seed).spawn(n)[i]``: independent streams for every run,
whatever *n*). The run's generator is ``np.random.default_rng(seed_i)``, so a single run can be
reproduced from the ``seed`` column of the table alone. Nothing depends on which worker runs
it or when.

The generator draws one variate per dispersion, in the file's order (adding a dispersion at
the end leaves the earlier factors of every run unchanged):

* ``normal``: :math:`s = \mu + \sigma z`, :math:`z` from ``standard_normal()``;
* ``uniform``: :math:`s = a + (b - a) u`, :math:`u` from ``random()`` (in [0, 1));
* ``log-normal``: :math:`s = m\,e^{\sigma z}` (*m* the median, :math:`\sigma` that of
  :math:`\ln s`), :math:`z` from ``standard_normal()``.

A zero spread gives the mean, the bound or the median exactly (the model as given when 1).
"""

import numpy as np


def run_seed(campaign_seed, run):
    """Return the seed (a 64-bit integer) of run ``run`` of a campaign (module docstring)."""
    sequence = np.random.SeedSequence(int(campaign_seed), spawn_key=(int(run),))
    return int(sequence.generate_state(1, np.uint64)[0])


def sample_factors(dispersions, seed):
    """
    Return the scale factors of one run: one per dispersion, in order (list of float).

    Parameters
    ----------
    dispersions : sequence of Dispersion
        The campaign's dispersions.
    seed : int
        The run's seed (:func:`run_seed`).

    """
    rng = np.random.default_rng(seed)
    out = []
    for d in dispersions:
        if d.distribution == 'uniform':
            low, high = d.value('low'), d.value('high')
            out.append(low + (high - low) * float(rng.random()))
        elif d.distribution == 'normal':
            out.append(d.value('mean') + d.value('sigma') * float(rng.standard_normal()))
        else:
            sigma = d.value('sigma')
            z = float(rng.standard_normal())
            out.append(d.value('median') * (float(np.exp(sigma * z)) if sigma else 1.0))
    return out
