"""Each metric beside the paper's value, a verdict, and what an odd-looking value means."""

from __future__ import annotations

import math

from myrmex_bringup.experiments.targets import judge, metrics_table

WALK = {'control': {'pitch_p95_deg': 0.3, 'roll_p95_deg': 2.0, 'cog_inside_fraction': 0.84,
                    'min_margin_m': -0.015, 'distance_m': 0.6},
        'no_control': {'pitch_p95_deg': 18.0},
        'pitch_reduction': 60.0, 'roll_reduction': math.nan}


def test_verdicts_against_the_papers_bounds() -> None:
    verdicts = judge('walk', WALK)
    control = verdicts['control']
    assert control['pitch_p95_deg']['verdict'] == 'met'
    assert control['roll_p95_deg']['verdict'] == 'NOT MET'
    assert '0.55' in control['roll_p95_deg']['paper']
    assert control['cog_inside_fraction']['verdict'] == 'NOT MET'
    assert control['min_margin_m']['verdict'] == 'NOT MET'
    assert control['distance_m']['verdict'] == ''  # the paper gives no number
    assert verdicts['no_control']['pitch_p95_deg']['verdict'] == ''
    assert verdicts['']['pitch_reduction']['verdict'] == 'met'
    assert verdicts['']['roll_reduction']['verdict'] == 'NOT MET'  # NaN is not a result


def test_the_table_explains_a_negative_margin_and_a_fraction_below_one() -> None:
    lines = metrics_table('walk', WALK)
    margin = next(line for line in lines if 'min_margin_m' in line)
    assert '-0.015' in margin and 'NOT MET' in margin
    assert 'negative: the CoG was that far outside the support polygon' in margin
    inside = next(line for line in lines if 'cog_inside_fraction' in line)
    assert 'fewer than 3 feet loaded' in inside


def test_rig_and_step_bounds() -> None:
    rig = judge('platform', {'platform_six': {'worst_error_2s_after_stop_deg': 0.09,
                                              'peak_error_deg': 4.4}})['platform_six']
    assert rig['worst_error_2s_after_stop_deg']['verdict'] == 'met'
    assert rig['peak_error_deg']['verdict'] == ''
    steps = judge('steps', {'steps': {'x_mm': 10.3, 'yaw_deg': 7.0}})['steps']
    assert steps['x_mm']['verdict'] == 'met' and steps['yaw_deg']['verdict'] == 'NOT MET'
