"""The MCAP library (no ROS): rosbag2-compatible writing, tolerant reading, recovery and
inspection of the rig's logs.  Layer above ``analysis``, below ``nodes`` (docs/ARCHITECTURE.md).

* :mod:`.schemas` -- message definitions, type hashes and QoS as rosbag2 stores them;
* :mod:`.writer` -- :class:`Rosbag2McapWriter`;
* :mod:`.reader` -- :class:`McapLog` (tolerant reading), :class:`Problem`, :func:`explain`;
* :mod:`.recover` -- :func:`recover`;
* :mod:`.logs` -- what is in a log: statistics, parameter changes, series and plots.
"""
from .reader import LogError, LogScan, McapLog, Problem, explain
from .recover import RecoverResult, recover
from .schemas import (INFINITE_NS, SchemaNotFound, full_type, parse_qos_yaml, qos_dict, qos_yaml,
                      ros2msg_schema, share_dirs, split_type, type_hash)
from .writer import Rosbag2McapWriter, TopicEntry, bag_metadata_yaml

__all__ = ['INFINITE_NS', 'LogError', 'LogScan', 'McapLog', 'Problem', 'RecoverResult',
           'Rosbag2McapWriter', 'SchemaNotFound', 'TopicEntry', 'bag_metadata_yaml', 'explain',
           'full_type', 'parse_qos_yaml', 'qos_dict', 'qos_yaml', 'recover', 'ros2msg_schema',
           'share_dirs', 'split_type', 'type_hash']
