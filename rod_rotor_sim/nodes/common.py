"""What every node of the rig shares: the default namespace, stamps, diagnostics key/values and
the node life cycle (:func:`run_node`).  Nodes import this, never each other.
"""
from __future__ import annotations

import sys

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import KeyValue
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

from rod_rotor_sim.params import ConfigError

DEFAULT_NAMESPACE = 'rotor'


def to_stamp(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def set_stamp(stamp: Time, t: float) -> None:
    ns = int(round(t * 1e9))
    stamp.sec = ns // 1_000_000_000
    stamp.nanosec = ns % 1_000_000_000


def kv(key: str, value) -> KeyValue:
    if isinstance(value, float):
        value = f'{value:.6g}'
    return KeyValue(key=key, value=str(value))


def run_node(node_cls, args=None) -> int:
    """init, construct, spin until SIGINT/SIGTERM, clean shutdown; 2 on a config error."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_cls()
        rclpy.spin(node)
    except (ConfigError, ParameterException) as exc:
        print(f'{node_cls.__name__}: configuration error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # SIGTERM shuts the context down from the signal handler; a publish that was under
        # way then fails with "context is invalid": that is the shutdown, not an error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
