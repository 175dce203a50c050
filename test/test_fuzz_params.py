"""Fuzz test (hypothesis) of the parameter surface (issue 10).

* Run-time parameter changes of every name (and unknown ones) with values of every ROS type,
  NaN/inf and out-of-range numbers: each is either applied (and then visible in the node's
  values) or rejected with a non-empty reason, and the simulator keeps publishing.
* Params-file contents (well-formed sections with random names/values, bare scalars, lists,
  random text): start-up is either refused with a one-line reason (StartupError /
  ConfigError / ParameterException) or the node comes up with validated values.

Runs in-process on one simulator with modest example counts (a few seconds).
"""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.ros

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
INTS = st.integers(min_value=-2 ** 63, max_value=2 ** 63 - 1)
TEXT = st.text(max_size=12)
SCALARS = st.one_of(st.booleans(), INTS, FLOATS, TEXT)
VALUES = st.one_of(SCALARS, st.lists(st.booleans(), min_size=1, max_size=3),
                   st.lists(INTS, min_size=1, max_size=3),
                   st.lists(FLOATS, min_size=1, max_size=3),
                   st.lists(TEXT, min_size=1, max_size=3))


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_runtime_changes_are_applied_or_rejected_and_publishing_goes_on(rclpy_context):
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import ParameterNotDeclaredException
    from rclpy.parameter import Parameter

    from rod_rotor_sim.nodes.simulator import SimulatorNode
    sim = SimulatorNode(context=rclpy_context,
                        parameter_overrides=[Parameter('bearing.model', value='short')])
    sim.pacer.set_rtf(0.0, 0.0, 0.0)             # every tick integrates: fast and repeatable
    names = sorted(sim.specs) + ['totally_unknown', 'use_sim_time', 'speed_rpm']
    outcome = {'applied': 0, 'rejected': 0}

    runtime = sorted(n for n, sp in sim.specs.items() if sp.runtime)

    def plausible(name):
        # values a user would try: inside and just outside the documented range
        sp = sim.specs.get(name)
        if sp is None or sp.low is None or sp.high is None or isinstance(sp.default, bool):
            return VALUES
        lo, hi = float(sp.low), float(sp.high)
        return st.one_of(st.floats(lo, hi), st.sampled_from([lo, hi, hi * 1.5 + 1, lo - 1.0]))

    @settings(max_examples=70, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def change(data):
        name = data.draw(st.one_of(st.sampled_from(names), st.sampled_from(runtime)), 'name')
        pick = data.draw(st.integers(0, 2), 'kind')      # 2 of 3: a plausible number
        value = data.draw(VALUES if pick == 0 else plausible(name), 'value')
        before = dict(sim.values)
        try:
            param = Parameter(name, value=value)
        except Exception:                       # not representable as a ROS parameter at all
            return
        try:
            res = sim.set_parameters([param])[0]
        except ParameterNotDeclaredException as exc:    # the service answers with this text
            res = SetParametersResult(successful=False, reason=str(exc))
        if res.successful:
            outcome['applied'] += 1
            if name in sim.specs:
                assert _same(sim.values[name], sim.specs[name].validate(value))
            # back to where we were, so every example starts from a running rotor
            restore = Parameter(name, value=before[name]) if name in before else None
            if restore is not None:
                assert sim.set_parameters([restore])[0].successful
        else:
            outcome['rejected'] += 1
            assert res.reason.strip(), f'{name}={value!r} rejected without a reason'
            assert sim.values == before or all(
                _same(sim.values[k], before[k]) for k in before), 'a rejected change leaked'
        sim.pacer.set_rtf(0.0, 0.0, 0.0)
        n = sim.published
        for _ in range(3):
            sim._tick()
        assert not sim.paused_reason, sim.paused_reason
        assert sim.published > n, f'no samples after {name}={value!r}'
    try:
        change()
    finally:
        sim.destroy_node()
    assert outcome['applied'] and outcome['rejected']
    print(f'runtime fuzz: {outcome}')


NAMES = st.sampled_from(['window_revs', 'spectrum_every_revs', 'poincare_points',
                         'spectrum_max_order', 'keyphasor.mark_deg', 'speed_change_tolerance',
                         'use_sim_time', 'totally_unknown'])
SECTION = st.dictionaries(NAMES, st.one_of(SCALARS, st.lists(INTS, min_size=1, max_size=2),
                                           st.none()), max_size=4)
DOCS = st.one_of(
    st.builds(lambda node, p: {node: {'ros__parameters': p}},
              st.sampled_from(['rotor_analyzer', '/**', '/rotor/rotor_analyzer', 'other']),
              SECTION),
    SCALARS, st.lists(SCALARS, max_size=3), st.none())


def test_params_file_contents_start_the_node_or_are_refused_with_a_reason(tmp_path, ros_env):
    import yaml
    from rclpy.context import Context
    from rclpy.exceptions import ParameterException

    from rod_rotor_sim.nodes.analyzer import AnalyzerNode
    from rod_rotor_sim.nodes.common import StartupError, init_ros
    from rod_rotor_sim.params import ConfigError
    path = tmp_path / 'fuzz.yaml'
    outcome = {'started': 0, 'refused': 0}

    @settings(max_examples=40, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(doc=DOCS, raw=st.one_of(st.none(), st.text(max_size=40)))
    def start(doc, raw):
        path.write_text(raw if raw is not None else yaml.safe_dump(doc))
        ctx = Context()
        args = ['analyzer', '--ros-args', '--params-file', str(path)]
        try:
            init_ros(args, context=ctx)
        except StartupError as exc:
            outcome['refused'] += 1
            assert str(exc).strip() and '\n' not in str(exc)
            return
        try:
            node = AnalyzerNode(context=ctx)
        except (ConfigError, ParameterException, ValueError) as exc:
            outcome['refused'] += 1
            assert str(exc).strip()
        else:
            outcome['started'] += 1
            for name, spec in node.specs.items():          # whatever was applied is valid
                assert _same(node.values[name], spec.validate(node.values[name]))
            node.destroy_node()
        finally:
            ctx.try_shutdown()
    start()
    assert outcome['started'] and outcome['refused']
    print(f'params-file fuzz: {outcome}')
