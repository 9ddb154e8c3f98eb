r"""
Random vibration as a campaign quantity (``record.random``): closed form under a dispersion.

Two bodies on an axial spring *k* (campaign_harness's pair), a white force PSD :math:`S_0` on
the outer body *B* along the spring: the relative coordinate is one mode of reduced mass
:math:`\mu`, and the interface load :math:`L = -k r` has
:math:`H_L = -(k/m_2) / (\omega_r^2 - \omega^2 + 2 i\zeta\omega_r\omega)`, so (one-sided PSD
in hertz) :math:`\sigma_L^2 = (k/m_2)^2 S_0 / (8\zeta\omega_r^3)`. A stiffness factor *s*
scales *k* and :math:`\omega_r^2`: :math:`\sigma_L \propto s^{1/4}`, checked in every run.
"""

import math
import os

from campaign_harness import K, M2, MU, spring_pair, table, write
from discus_ros.campaign.execution import run_campaign
from discus_ros.campaign.spec import load_campaign
from discus_ros.core.errors import ModelError
import pytest

ZETA = 0.02


def campaign(tmp_path, limit=True, **random):
    write(tmp_path / 'white.csv', 'frequency_hz,psd\n1e-5,40\n1e4,40\n')
    write(tmp_path / 'limit.csv', 'center_hz,rms\n1.6,5\n2,5\n2.5,5\n')
    spec = {'input': 'B:fx', 'psd': 'white.csv'}
    rec = {'inputs': [spec], 'outputs': ['load:B:fx', 'acceleration:B:ax']}
    if limit:
        rec['limit'] = 'limit.csv'
    rec.update(random)
    return write(tmp_path / 'camp.yaml', {
        'model': os.path.basename(spring_pair(tmp_path)), 'seed': 3, 'samples': 12,
        'duration': 0.1, 'dt': 0.1, 'damping': ZETA, 'cases': [{'name': 'free', 'events': []}],
        'dispersions': [{'parameter': 'stiffness:B:x', 'distribution': 'normal',
                         'sigma': 0.1}],
        'record': {'interface_loads': False, 'random': rec}})


def test_rms_and_worst_margin_follow_the_closed_form_in_every_run(tmp_path):
    c = load_campaign(campaign(tmp_path))
    # An SI limit ('rms') applies to every output.
    assert c.columns[-6:] == ['rms_load:B.fx', 'rms_acceleration:B.ax',
                              'worst_margin_load:B.fx', 'worst_band_hz_load:B.fx',
                              'worst_margin_acceleration:B.ax',
                              'worst_band_hz_acceleration:B.ax']
    run_campaign(c, str(tmp_path / 'out'), serial=True, progress=False)
    rows = table(tmp_path / 'out' / 'runs.csv')
    assert len(rows) == 12
    for row in rows:
        s = float(row['stiffness:B:x'])
        wr = math.sqrt(s * K / MU)
        sigma = (s * K / M2) * math.sqrt(40.0 / (8 * ZETA * wr ** 3))
        # The tails outside the PSD's 1e-5..1e4 Hz: below 1e-6 of the variance.
        assert float(row['rms_load:B.fx']) == pytest.approx(sigma, rel=1e-6)
        # The resonance (about 1.8 Hz) sits in the 1.6 or 2 Hz band: the worst of the three.
        fr = wr / (2 * math.pi)
        band = float(row['worst_band_hz_load:B.fx'])
        assert band in (1.6, 2.0) and abs(math.log10(fr / band)) < 0.06
        assert 0 < float(row['worst_margin_load:B.fx']) < 5 / (0.5 * sigma)


def test_bad_random_record_names_the_field(tmp_path):
    with pytest.raises(ModelError, match=(r"camp.yaml: field 'record.random': output "
                                          r'load:Nobody: unknown interface child')):
        load_campaign(campaign(tmp_path, outputs=['load:Nobody']))
    write(tmp_path / 'bad.csv', 'frequency_hz,psd\n1,1\n2,x\n')
    with pytest.raises(ModelError, match=r"bad.csv: row 3, field 'psd': expected a number"):
        load_campaign(campaign(tmp_path, inputs=[{'input': 'B:fx', 'psd': 'bad.csv'}]))
    with pytest.raises(ModelError, match=r"field 'record.random.inputs\[0\]'"):
        load_campaign(campaign(tmp_path, inputs=[{'input': 'B:fx'}]))
