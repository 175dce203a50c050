"""The MCAP library (no ROS): rosbag2-compatible writing, tolerant reading, recovery and
inspection of the rig's logs.  Layer above ``analysis``, below ``nodes`` (docs/ARCHITECTURE.md).

* :mod:`.schemas` -- message definitions, type hashes and QoS as rosbag2 stores them;
* :mod:`.writer` -- :class:`Rosbag2McapWriter`;
* :mod:`.reader` -- :class:`McapLog` (tolerant reading), :class:`Problem`, :func:`explain`;
* :mod:`.recover` -- :func:`recover`;
* :mod:`.logs` -- what is in a log: statistics, parameter changes, series and plots.
"""
from rod_rotor_sim._lazy import lazy_getattr as _lazy_getattr

#: where each name of the package comes from: imported on first use (PEP 562), so that
#: a reader (``plot``) does not compile and run the writer, recover and their imports
_WHERE = {
    **dict.fromkeys(['LogError', 'LogScan', 'McapLog', 'Problem', 'explain'], '.reader'),
    **dict.fromkeys(['RecoverResult', 'recover'], '.recover'),
    **dict.fromkeys(['INFINITE_NS', 'SchemaNotFound', 'full_type', 'parse_qos_yaml', 'qos_dict',
                     'qos_yaml', 'ros2msg_schema', 'share_dirs', 'split_type', 'type_hash'],
                    '.schemas'),
    **dict.fromkeys(['Rosbag2McapWriter', 'TopicEntry', 'bag_metadata_yaml'], '.writer'),
}


__getattr__ = _lazy_getattr(__name__, _WHERE, globals())

__all__ = sorted(_WHERE)
