"""The rosbags typestore of this project: ROS 2 Jazzy standard types plus uvms_msgs.

The uvms_msgs definitions are read from the installed package share (``share/uvms_msgs/msg/*.msg``),
falling back to the source tree, so bags written and read by the project carry the exact definitions
the nodes were built with.
"""
import functools
import os
import pathlib

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

_SOURCE_MSG_DIR = pathlib.Path(__file__).resolve().parents[2] / 'uvms_msgs' / 'msg'


def uvms_msg_dir():
    """Directory holding the uvms_msgs .msg files (installed share first, then the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = pathlib.Path(get_package_share_directory('uvms_msgs')) / 'msg'
        if installed.is_dir():
            return installed
    except (ImportError, LookupError, ValueError):
        pass
    repo = os.environ.get('UVMS_REPO_ROOT')
    if repo and (pathlib.Path(repo) / 'ros2_ws/src/uvms_msgs/msg').is_dir():
        return pathlib.Path(repo) / 'ros2_ws/src/uvms_msgs/msg'
    return _SOURCE_MSG_DIR


@functools.lru_cache(maxsize=1)
def project_typestore():
    """Typestore with Jazzy's standard messages and every uvms_msgs/msg/* type registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    msg_dir = uvms_msg_dir()
    for path in sorted(msg_dir.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'uvms_msgs/msg/{path.stem}'))
    if not types:
        raise FileNotFoundError(f'no uvms_msgs .msg files found in {msg_dir}')
    store.register(types)
    return store
