"""QoS of a subscription to a topic discovered in the graph: the one every current publisher of it
matches (best effort if any publisher is, transient local if all are). Used by the recorder for its
extra topics and by the Foxglove bridge for every topic."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def publisher_matching_qos(publisher_infos, depth):
    """QoSProfile (keep last ``depth``) compatible with every publisher in ``publisher_infos``
    (rclpy TopicEndpointInfo list, as from Node.get_publishers_info_by_topic)."""
    best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in publisher_infos)
    latched = bool(publisher_infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in publisher_infos
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
