"""Ask a running node for its parameters through the standard rcl_interfaces services (what
`ros2 param list/get/describe` call) and read its /diagnostics report; print the answers as JSON.

    python param_client.py NODE NAME [NAME ...]      (NODE fully qualified, e.g. /uvms/kinematic_cbf)
Output: {"services": bool, "list": [...], "get": {name: value}, "describe": {name: {...}},
         "diagnostics": {key: value}}   ("services": false and no list/get/describe if none answered
         within 30 s, or --wait=S, of the node's first /diagnostics report; diagnostics {} if no report came
         within 120 s)
"""

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters

VALUE_FIELD = {
    ParameterType.PARAMETER_BOOL: "bool_value",
    ParameterType.PARAMETER_INTEGER: "integer_value",
    ParameterType.PARAMETER_DOUBLE: "double_value",
    ParameterType.PARAMETER_STRING: "string_value",
    ParameterType.PARAMETER_STRING_ARRAY: "string_array_value",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
}


def call(node, client, request):
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
    return future.result()


def main(target, names, wait_s=30.0):
    rclpy.init()
    node = rclpy.create_node("param_client")
    report = {}
    node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: report.update({kv.key: kv.value for s in m.status if s.name == target for kv in s.values}),
        10,
    )
    clients = {
        "list": node.create_client(ListParameters, f"{target}/list_parameters"),
        "get": node.create_client(GetParameters, f"{target}/get_parameters"),
        "describe": node.create_client(DescribeParameters, f"{target}/describe_parameters"),
    }
    # first the node's own report on /diagnostics (1 Hz): the node is up and running, whatever its
    # start-up took, so that a missing service is missing and not merely not yet there
    deadline = time.monotonic() + 120.0
    while not report and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.2)
    out = {"services": all(c.wait_for_service(timeout_sec=wait_s) for c in clients.values())}
    if out["services"]:
        out["list"] = sorted(call(node, clients["list"], ListParameters.Request()).result.names)
        values = call(node, clients["get"], GetParameters.Request(names=names)).values
        out["get"] = {
            n: (lambda v: list(v) if not isinstance(v, (bool, int, float, str)) else v)(
                getattr(v, VALUE_FIELD[v.type])
            )
            for n, v in zip(names, values)
        }
        descriptors = call(node, clients["describe"], DescribeParameters.Request(names=names)).descriptors
        out["describe"] = {
            d.name: {
                "type": d.type,
                "read_only": d.read_only,
                "description": d.description,
                "range": [[r.from_value, r.to_value] for r in (*d.floating_point_range, *d.integer_range)],
            }
            for d in descriptors
        }
    out["diagnostics"] = report
    print(json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    wait = 30.0
    args = sys.argv[1:]
    if args and args[0].startswith("--wait="):
        wait = float(args.pop(0).split("=", 1)[1])
    sys.exit(main(args[0], args[1:], wait))
