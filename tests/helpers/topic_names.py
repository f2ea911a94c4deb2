"""Names of the topic table as a graph started with the defaults has them (absolute), for tests that
look at a graph from outside (a Foxglove client, a layout file): absolute names as they are, relative
ones resolved in the table's default namespace (uvms_ros_common.topics.DEFAULT_NAMESPACE)."""

from uvms_ros_common import topics


def absolute(name):
    if name.startswith("/"):
        return name
    return f"{topics.DEFAULT_NAMESPACE.rstrip('/')}/{name}"


def project_topics():
    """{absolute name: type} of the project's topics."""
    return {absolute(name): type_name for name, type_name in topics.PROJECT_TOPICS.items()}
