"""ROS parameter plumbing generated from :data:`rod_rotor_sim.params.SCHEMA`.

Physical parameters come from SCHEMA; the node-only settings (rates, pacing, probes) are
declared here as :class:`ParamSpec` too, so that descriptors, validation and the README table
come from one list.  Only :func:`descriptor` and :func:`declare_all` need rclpy; the rest is pure
Python and unit-tested without DDS.

``python -m rod_rotor_sim.nodes.ros_params`` prints the markdown parameter tables.
"""
from __future__ import annotations

import sys
from typing import Any, Callable, Iterable, Mapping

from rod_rotor_sim.analysis.alarms import ALARM_SCHEMA
from rod_rotor_sim.params import (SCHEMA, ConfigError, ParamSpec, RotorParams, load_config,
                                  to_dimensionless)

_p = ParamSpec

# Settings of the simulator node that are not rotor physics (names are the contract).
SIMULATOR_SCHEMA: dict[str, ParamSpec] = {s.name: s for s in [
    _p('config_file', 'paper_rotor.yaml', '', 'rotor config (ROS params file) loaded first; '
       'parameters given with --params-file / -p override its values'),
    _p('publish_rate_hz', 1000.0, 'Hz', 'rate of the per-sample topics (resampled from the '
       'integration samples, simulation time)', 1.0, 20000.0, runtime=True),
    _p('real_time_factor', 1.0, '', 'simulation seconds per wall second; 0 = as fast as '
       'possible', 0.0, 1000.0, runtime=True),
    _p('publish_clock', True, '', 'publish /clock (only one simulator per domain should)'),
    _p('keyphasor.mark_deg', 0.0, 'deg', 'shaft angle of the keyphasor mark', -360.0, 360.0),
    _p('waveform.block_samples', 0, '', 'waveform samples per block (the waveform carries '
       '256 samples per revolution whatever the step; 0 = one revolution, 256)', 0, 100000),
    _p('probes.sensitivity_v_per_mm', 7.87, 'V/mm', 'proximity probe scale factor (API 670: '
       '7.87 V/mm = 200 mV/mil)', 0.1, 100.0),
    _p('probes.gap_mm', 1.27, 'mm', 'probe gap with the journal centred (gap voltage '
       '-sensitivity x gap)', 0.0, 10.0),
    _p('probes.x_angle_deg', 45.0, 'deg', 'X probe position from top dead centre, positive '
       'toward +x', -180.0, 180.0),
    _p('probes.y_angle_deg', -45.0, 'deg', 'Y probe position from top dead centre, positive '
       'toward +x', -180.0, 180.0),
    _p('probes.noise_v', 0.0, 'V', 'rms white noise added to each probe voltage', 0.0, 10.0,
       runtime=True),
    _p('probes.runout_um', 0.0, 'um', 'combined mechanical/electrical runout, peak to peak '
       '(a fixed 1X + 2X surface pattern)', 0.0, 1000.0, runtime=True),
    _p('probes.glitch_rate_hz', 0.0, 'Hz', 'mean rate of probe glitches (single-sample '
       'spikes of a loose connector or a scratched target) per probe', 0.0, 1000.0,
       runtime=True),
    _p('probes.glitch_v', 2.0, 'V', 'size of a probe glitch (sign random)', 0.0, 24.0,
       runtime=True),
    _p('probes.seed', 0, '', 'seed of the probe noise generator', 0, 2 ** 31 - 1),
    _p('diagnostics_period_s', 1.0, 's', 'wall-clock period of the /diagnostics summary',
       0.05, 60.0),
    _p('wait_for_subscribers', 0, '', 'simulation time starts only once every data topic has '
       'this many matched subscribers (then start_delay), or after wait_timeout; 0 = at once',
       0, 1000),
    _p('wait_timeout', 30.0, 's', 'longest wait for wait_for_subscribers (then it starts '
       'anyway, with a warning)', 0.0, 3600.0),
    _p('start_delay', 0.5, 's', 'wall time after the subscribers matched before simulation '
       'time starts (the subscriber side of a DDS match completes later)', 0.0, 60.0),
]}

ANALYZER_SCHEMA: dict[str, ParamSpec] = {s.name: s for s in [
    _p('window_revs', 32, 'rev', 'length of the sliding spectrum window', 4, 4096),
    _p('spectrum_every_revs', 8, 'rev', 'publish spectra, orders and motion class every N '
       'revolutions', 1, 4096),
    _p('poincare_points', 64, '', 'Poincare points per station used for the motion class',
       8, 4096),
    _p('spectrum_max_order', 8.0, 'X', 'highest running-speed order kept in the published '
       'spectra', 0.5, 1000.0, runtime=True),
    _p('keyphasor.mark_deg', 0.0, 'deg', "shaft angle of the once-per-rev reference (keep equal "
       "to the simulator's keyphasor.mark_deg)", -360.0, 360.0),
    _p('speed_change_tolerance', 0.01, '', 'relative speed change that restarts the windows',
       1e-4, 1.0, runtime=True),
    _p('trend_every_revs', 1, 'rev', 'publish the trends (direct, gap, 0.5X/1X/2X vectors) every '
       'N revolutions', 1, 4096, runtime=True),
    _p('trend_window_revs', 2, 'rev', 'revolutions of the trend values (tracking filter '
       'length; even: 0.5X defined, >= 4: Hann)', 1, 64),
    _p('probes.sensitivity_v_per_mm', 7.87, 'V/mm', "probe scale factor of the trend "
       "conversion V -> m (keep equal to the simulator's)", 0.1, 100.0),
    _p('probes.x_angle_deg', 45.0, 'deg', "X probe position from top dead centre, positive "
       "toward +x (keep equal to the simulator's; disks: virtual probes)", -180.0, 180.0),
    _p('probes.y_angle_deg', -45.0, 'deg', "Y probe position from top dead centre, positive "
       "toward +x (keep equal to the simulator's; disks: virtual probes)", -180.0, 180.0),
    _p('slow_roll.low_rpm', 0.0, 'rpm', 'slow-roll compensation (analysis/slow_roll.py): lower '
       'end of the speed range whose mean 1X vector is subtracted from every published 1X '
       'vector (trend X_1X/Y_1X, orders x/y 1X)', 0.0, 20000.0),
    _p('slow_roll.high_rpm', 0.0, 'rpm', 'upper end of the slow-roll speed range; 0 = no '
       'compensation', 0.0, 20000.0),
]}

# The monitor node: its own heartbeat, then every alarm setting (rod_rotor_sim.analysis.alarms).
MONITOR_SCHEMA: dict[str, ParamSpec] = {
    'heartbeat_s': _p('heartbeat_s', 0.5, 's', 'alarm states are published at every change and '
                      'otherwise once per this much simulation time per station', 0.01, 3600.0,
                      runtime=True),
    **ALARM_SCHEMA,
}

# Parameters the set-parameters callback passes through untouched (declared by rclpy itself).
PASSTHROUGH = {'use_sim_time', 'start_type_description_service'}


def simulator_specs() -> dict[str, ParamSpec]:
    """Every parameter of the simulator node: node settings, then the rotor SCHEMA."""
    return {**SIMULATOR_SCHEMA, **SCHEMA}


def descriptor(spec: ParamSpec):
    """rcl_interfaces ParameterDescriptor for a spec: type, range, read_only, unit text."""
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                    ParameterType)
    unit = f' [{spec.unit}]' if spec.unit else ''
    d = ParameterDescriptor(name=spec.name, description=spec.description + unit,
                            read_only=not spec.runtime)
    if spec.choices is not None:
        d.type = ParameterType.PARAMETER_STRING
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    elif isinstance(spec.default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(spec.default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if spec.low is not None and spec.high is not None:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
    elif isinstance(spec.default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        # accept `speed_rpm 3000` (an integer on the command line) for a double parameter;
        # the set-parameters callback still rejects every non-number with a reason
        d.dynamic_typing = True
        if spec.low is not None and spec.high is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_STRING
    return d


def _ros_default(spec: ParamSpec, value: Any) -> Any:
    # rclpy infers the parameter type from the default: keep floats floats (2e7 from YAML
    # may be an int after a user edit) so that the declared type matches the descriptor.
    if isinstance(spec.default, float) and not isinstance(spec.default, bool):
        return float(value)
    return value


def declare_all(node, specs: Mapping[str, ParamSpec],
                defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Declare every spec on ``node`` (overrides from --params-file / -p apply) and return the
    validated values.  Raises :class:`ConfigError` naming the first bad value.
    """
    from rclpy.exceptions import InvalidParameterTypeException
    defaults = defaults or {}
    values = {}
    for name, spec in specs.items():
        if node.has_parameter(name):
            value = node.get_parameter(name).value
        else:
            try:
                value = node.declare_parameter(
                    name, _ros_default(spec, defaults.get(name, spec.default)),
                    descriptor(spec)).value
            except InvalidParameterTypeException as exc:
                # -p name:=off: ROS reads off/on/yes/no/true/false as a boolean
                hint = (' (ROS read a boolean: off/on/yes/no are not names; pass one of '
                        f'{list(spec.choices)})' if spec.choices else '')
                raise ConfigError(f'{exc}{hint}') from None
        values[name] = spec.validate(value)
    return values


def validate_changes(specs: Mapping[str, ParamSpec], current: Mapping[str, Any],
                     changes: Mapping[str, Any]) -> tuple[dict[str, Any], str]:
    """Check a set of parameter changes as one transaction.

    Returns ``(coerced, '')`` on success or ``({}, reason)``: unknown names, read-only
    parameters, wrong types, NaN/inf, out of range and inconsistent rotor parameters (e.g.
    a non positive-definite shaft) are all rejected with a reason a caller can show.
    """
    coerced: dict[str, Any] = {}
    for name, value in changes.items():
        if name in PASSTHROUGH:
            continue
        spec = specs.get(name)
        if spec is None:
            return {}, f'unknown parameter {name!r}'
        if not spec.runtime:
            return {}, f'{name} is fixed at start (restart the node to change it)'
        try:
            coerced[name] = spec.validate(value)
        except ConfigError as exc:
            return {}, str(exc)
    rotor = {k: v for k, v in coerced.items() if k in SCHEMA}
    if rotor:
        try:
            RotorParams({k: current[k] for k in SCHEMA}).with_updates(rotor)
        except ConfigError as exc:
            return {}, str(exc)
    return coerced, ''


def unknown_names(given: Iterable[str], known: Iterable[str]) -> list[tuple[str, str]]:
    """Names in ``given`` that are not in ``known``, each with the closest known name
    (difflib; '' only if ``known`` is empty): what a node warns about at start
    (``-p totally_unknown:=1.0``).
    """
    import difflib
    known = sorted(set(known))
    out = []
    for name in given:
        if name in known:
            continue
        # the best match even if it is a poor one: a hint beats silence
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.0)
        out.append((name, close[0] if close else ''))
    return out


def config_name_warnings(config, extra: Iterable[str]) -> list[str]:
    """One line per name of config file ``config`` (its :attr:`RotorParams.extra`) that the
    simulator node does not know either, with the closest known name: what the tools that read
    a config without the node (``simulate``, ``bifurcation``, the offline engine) warn of.
    """
    out = []
    for name, close in unknown_names(sorted(extra), simulator_specs()):
        hint = f'; closest known name: {close!r}' if close else ''
        out.append(f'{config}: {name!r} is not a parameter, ignored{hint}')
    return out


# ----------------------------------------------------------------------------------------------
# README / docs/NODES.md tables
# ----------------------------------------------------------------------------------------------
# name -> (symbol, value in the paper's dimensionless model for the given config)
_DIMLESS: dict[str, tuple[str, Callable]] = {
    'speed_rpm': ('ω̄ = ω √(c/g)', lambda d, v: d.wbar),
    'gravity': ('time scale √(c/g)', lambda d, v: None),
    'shaft.k11': ('K11 = k11 c/(m g)', lambda d, v: d.k11),
    'shaft.disk_1.k14': ('K14 = k14/(m g)', lambda d, v: d.k14[0]),
    'shaft.disk_2.k14': ("K'14 = k'14/(m g)", lambda d, v: d.k14[1]),
    'shaft.k44': ('K44 = k44/(m g c)', lambda d, v: d.k44),
    'journal_a.mass': ('m̄A = mA/m', lambda d, v: d.m_a),
    'journal_b.mass': ('m̄B = mB/m', lambda d, v: d.m_b),
    'disk_1.mass': ('m̄1 = m1/m', lambda d, v: d.m_disk[0]),
    'disk_2.mass': ('m̄2 = m2/m', lambda d, v: d.m_disk[1]),
    'disk_1.polar_inertia': ('J̄z1 = Jz1/(m c²)', lambda d, v: d.j_polar[0]),
    'disk_2.polar_inertia': ('J̄z2 = Jz2/(m c²)', lambda d, v: d.j_polar[1]),
    'disk_1.diametral_inertia': ('J̄d1 = Jd1/(m c²)', lambda d, v: d.j_diam[0]),
    'disk_2.diametral_inertia': ('J̄d2 = Jd2/(m c²)', lambda d, v: d.j_diam[1]),
    'unbalance.disk_1.eccentricity': ('ē1 = e1/c', lambda d, v: d.ecc[0]),
    'unbalance.disk_2.eccentricity': ('ē2 = e2/c', lambda d, v: d.ecc[1]),
    'contact.kb': ('Kb = kb c/(m g)', lambda d, v: d.kb),
    'contact.kr': ('KR = kR c³/(m g)', lambda d, v: d.kr),
    'bearing.clearance': ('length scale c (X = x/c)', lambda d, v: 1.0),
    'bearing.viscosity': ('σ = μ ω B R³/(m g c²) at ω̄ = 1', lambda d, v: d.sigma1),
    'bearing.length': ('L/D', lambda d, v: d.ld),
    'bearing.radius': ('L/D', lambda d, v: d.ld),
    'rub.stiffness': ('k_rub c/(m g)', lambda d, v: d.rub_stiffness),
}


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def _range(spec: ParamSpec) -> str:
    if spec.choices:
        return ', '.join(f'`{c}`' for c in spec.choices)
    if spec.low is None and spec.high is None:
        return '–'
    return f'{_fmt(spec.low)} … {_fmt(spec.high)}'


def markdown_table(specs: Iterable[ParamSpec], values: Mapping[str, Any] | None = None,
                   dimensionless: bool = False) -> str:
    """A markdown table: name, unit, range, default, runtime, (paper's dimensionless value)."""
    values = values or {}
    model = to_dimensionless(load_config()) if dimensionless else None
    head = ['name', 'unit', 'range', 'default', 'runtime']
    if dimensionless:
        head.append("paper rotor, dimensionless")
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for spec in specs:
        default = values.get(spec.name, spec.default)
        row = [f'`{spec.name}`', spec.unit or '–', _range(spec), _fmt(default),
               'yes' if spec.runtime else 'no (start)']
        if dimensionless:
            sym, fn = _DIMLESS.get(spec.name, ('–', lambda d, v: None))
            val = fn(model, default)
            row.append(sym if val is None else f'{sym} = {val:.5g}')
        lines.append('| ' + ' | '.join(row) + ' |')
    return '\n'.join(lines)


def parameter_tables() -> str:
    """The three parameter tables of docs/NODES.md (defaults as in config/paper_rotor.yaml)."""
    values = load_config().values
    return '\n\n'.join([
        '### Simulator node settings\n\n' + markdown_table(SIMULATOR_SCHEMA.values()),
        '### Rotor parameters of the simulator (config/paper_rotor.yaml)\n\n'
        + markdown_table(SCHEMA.values(), values, dimensionless=True),
        '### Analyzer\n\n' + markdown_table(ANALYZER_SCHEMA.values()),
    ])


BEGIN_MARK = ('<!-- parameter tables: generated by python -m rod_rotor_sim.nodes.ros_params '
              '--write -->')
END_MARK = '<!-- end of generated parameter tables -->'


def update_doc(path) -> bool:
    """Replace the generated section of ``path`` (docs/NODES.md, README.md); True if changed."""
    from pathlib import Path
    path = Path(path)
    text = path.read_text()
    head, rest = text.split(BEGIN_MARK, 1)
    _, tail = rest.split(END_MARK, 1)
    new = f'{head}{BEGIN_MARK}\n\n{parameter_tables()}\n\n{END_MARK}{tail}'
    if new != text:
        path.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    """Print the parameter tables; ``--write [FILE ...]`` updates the generated section in place
    (default: docs/NODES.md and README.md, which both carry the tables).
    """
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '--write':
        from pathlib import Path
        root = Path(__file__).resolve().parents[2]
        targets = argv[1:] or [root / 'docs' / 'NODES.md', root / 'README.md']
        for target in targets:
            print(f'{target}: {"updated" if update_doc(target) else "up to date"}')
        return 0
    print(parameter_tables())
    return 0


if __name__ == '__main__':
    sys.exit(main())
