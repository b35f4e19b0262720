"""capacity_store: round trip, atomic write, strict reading; the estimator's prior."""
import json
import os

import numpy as np
import pytest

from k11_px.capacity_store import NOMINAL_CAPACITY_STD, CapacityPrior, load_capacity, save_capacity
from k11_px.estimate import RoverEstimate
from k11_px.estimator import Estimator


def faded_estimate():
    e = RoverEstimate.at_rest(soc=0.5, t_s=1234.0)
    cm = np.array(e.cell_mean)
    cm[:, 3] = np.linspace(0.8, 1.0, 24)
    cc = np.array(e.cell_cov)
    cc[:, 3, 3] = np.linspace(1e-4, 4e-4, 24)
    return e.with_(cell_mean=cm, cell_cov=cc)


def test_round_trip(tmp_path):
    path = str(tmp_path / 'cap.json')
    e = faded_estimate()
    save_capacity(path, e, 'mission-7')
    pr = load_capacity(path, min_std=0.0)
    np.testing.assert_allclose(pr.mean, e.cell_mean[:, 3])
    np.testing.assert_allclose(pr.std, np.sqrt(e.cell_cov[:, 3, 3]))
    assert pr.mission_id == 'mission-7' and 'mission-7' in pr.message
    assert os.listdir(tmp_path) == ['cap.json']           # no temporary left behind
    assert np.all(load_capacity(path).std >= 0.01)       # floored between missions


def test_missing_file_gives_the_nominal_prior(tmp_path):
    pr = load_capacity(str(tmp_path / 'none.json'))
    assert np.all(pr.mean == 1.0) and np.all(pr.std == NOMINAL_CAPACITY_STD)
    assert 'not found' in pr.message


def write(tmp_path, doc):
    path = str(tmp_path / 'cap.json')
    with open(path, 'w') as fh:
        fh.write(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def good_doc():
    return {'format': 'k11_px.capacity/1', 'mission_id': 'm', 't_s': 1.0,
            'saved_utc': '2025-01-01T00:00:00Z', 'capacity_factor_mean': [1.0] * 24,
            'capacity_factor_std': [0.05] * 24}


@pytest.mark.parametrize('change, key', [
    (lambda d: d.pop('t_s'), 't_s'),
    (lambda d: d.update(extra=1), 'extra'),
    (lambda d: d.update(format='other'), 'format'),
    (lambda d: d['capacity_factor_mean'].pop(), 'capacity_factor_mean'),
    (lambda d: d['capacity_factor_mean'].__setitem__(3, 0.0), 'capacity_factor_mean'),
    (lambda d: d['capacity_factor_std'].__setitem__(0, -0.1), 'capacity_factor_std'),
    (lambda d: d['capacity_factor_std'].__setitem__(0, 'x'), 'capacity_factor_std'),
    (lambda d: d.update(mission_id=3), 'mission_id'),
])
def test_bad_files_name_the_file_and_key(tmp_path, change, key):
    d = good_doc()
    change(d)
    path = write(tmp_path, d)
    with pytest.raises(ValueError, match=key) as exc:
        load_capacity(path)
    assert path in str(exc.value)


def test_bad_json_and_nan(tmp_path):
    with pytest.raises(ValueError, match='JSON'):
        load_capacity(write(tmp_path, '{"format": '))
    doc = json.dumps(good_doc()).replace('0.05', 'NaN', 1)
    with pytest.raises(ValueError, match='cap.json'):
        load_capacity(write(tmp_path, doc))
    with pytest.raises(ValueError, match='top level'):
        load_capacity(write(tmp_path, '[1, 2]'))


def test_failed_save_keeps_the_previous_file(tmp_path):
    path = str(tmp_path / 'cap.json')
    save_capacity(path, faded_estimate(), 'first')
    e = faded_estimate()
    cm = np.array(e.cell_mean)
    cm[0, 3] = 2.0                                        # refused: not a capacity factor
    with pytest.raises(ValueError):
        save_capacity(path, e.with_(cell_mean=cm), 'second')
    assert load_capacity(path).mission_id == 'first'
    assert os.listdir(tmp_path) == ['cap.json']


def test_estimator_takes_the_prior(tmp_path):
    path = str(tmp_path / 'cap.json')
    save_capacity(path, faded_estimate(), 'm1')
    pr = load_capacity(path)
    e = Estimator(capacity_prior=pr).estimate()
    np.testing.assert_allclose(e.cell_mean[:, 3], pr.mean)
    np.testing.assert_allclose(np.sqrt(e.cell_cov[:, 3, 3]), pr.std)
    soc = e.cell_soc(Estimator().params)
    np.testing.assert_allclose(soc, soc[0])           # the fade does not move the SOC
    with pytest.raises(ValueError, match='CapacityPrior'):
        Estimator(capacity_prior=(np.ones(24), np.ones(24)))
    with pytest.raises(ValueError):
        CapacityPrior(np.ones(23), np.ones(23))
