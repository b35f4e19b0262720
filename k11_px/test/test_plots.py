"""Prognosis figures (k11_px.plots): PNG files are written."""
import numpy as np
import pytest

from k11_px.plots import rul_figure, time_to_limit_figure

PNG = b'\x89PNG\r\n\x1a\n'


def test_rul_figure_writes_png(tmp_path):
    t = np.linspace(0, 900, 10)
    r = 1000 - t
    out = rul_figure(str(tmp_path / 'rul.png'), t, r * 1.05, 1000.0, r * 0.9,
                     np.r_[r[:-1] * 1.2, np.inf])
    data = open(out, 'rb').read()
    assert out.endswith('rul.png') and data.startswith(PNG) and len(data) > 5000


def test_time_to_limit_figure_writes_png(tmp_path):
    t = np.array([300.0, 500.0, 700.0])
    out = time_to_limit_figure(str(tmp_path / 'ttl.png'), t, [1200.0, 1100.0, np.inf], 1089.0,
                               [1000.0, 1000.0, 900.0], [1500.0, np.inf, np.inf],
                               t_model_s=[1089.0, 1089.0, 1090.0])
    data = open(out, 'rb').read()
    assert data.startswith(PNG) and len(data) > 5000


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match='rul_mean_s'):
        rul_figure(str(tmp_path / 'a.png'), [0.0, 1.0], [np.nan, 1.0], 10.0)
    with pytest.raises(ValueError, match='path'):
        rul_figure(str(tmp_path / 'a.jpg'), [0.0, 1.0], [1.0, 1.0], 10.0)
    with pytest.raises(ValueError, match='folder'):
        time_to_limit_figure(str(tmp_path / 'no' / 'a.png'), [0.0], [1.0], 10.0)
