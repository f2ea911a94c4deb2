"""What the kinematic_cbf and dynamic_cbf nodes share: scenario loading, the controller core, the
plant-input subscriptions and their validation, a sim-time control timer. Shell code only."""
import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from uvms_cbf_control.closed_loop import build_system
from uvms_cbf_control.node_runtime import NODE_OPTIONS, ParameterValueError, Throttle, declare
from uvms_cbf_control.plant_inputs import PlantInputs
from uvms_cbf_control.scenario import ScenarioError, load_scenario

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

COMMON_PARAMETERS_HELP = """  scenario (string, "paper")      scenario name (uvms_bringup/scenarios) or path to a YAML file
  kinematic_cbf (bool, scenario)  ablation switches; each defaults to the scenario's value
  velocity_cbf (bool, scenario)
  energy_cbf (bool, scenario)
  stale_timeout (double, 0.1)     s of sim time after which an input sample is stale (not used)
  use_sim_time (bool, false)      run the control timer on /clock (set true in the graph)"""


class ControllerNode(Node):
    """Base: builds the same ControllerCore the headless loop builds, and keeps validated inputs."""

    def __init__(self, name, rate_key):
        super().__init__(name, **NODE_OPTIONS)
        scenario_arg = declare(self, 'scenario', 'paper', 'scenario name or YAML path')
        try:
            scenario = load_scenario(scenario_arg)
        except (ScenarioError, ValueError, OSError) as exc:
            raise ParameterValueError(f'scenario {scenario_arg!r}: {exc}') from None
        switches = {
            'kinematic_cbf': declare(self, 'kinematic_cbf', bool(scenario.kin['cbf_enabled']),
                                     'kinematic CBF filter on (ablation switch)'),
            'velocity_cbf': declare(self, 'velocity_cbf', bool(scenario.dyn['velocity_cbf']['enabled']),
                                    'velocity CBF row on (ablation switch)'),
            'energy_cbf': declare(self, 'energy_cbf', bool(scenario.dyn['energy_cbf']['enabled']),
                                  'energy CBF row on (ablation switch)'),
        }
        self.stale_timeout = declare(self, 'stale_timeout', 0.1, 'input staleness limit (sim s)',
                                     low=1e-3, high=10.0)
        try:
            self.system = build_system(scenario, switches)
        except (ScenarioError, ValueError) as exc:
            raise ParameterValueError(f'scenario {scenario_arg!r}: {exc}') from None
        self.scenario = scenario
        self.switches = switches
        self.core = self.system.core
        self.inputs = PlantInputs(self.stale_timeout)
        self.throttle = Throttle(2.0)
        self.create_subscription(Odometry, '/uvms/odom', self._guard(self.inputs.on_odometry),
                                 RELIABLE)
        self.create_subscription(JointState, '/uvms/joint_states',
                                 self._guard(self.inputs.on_joint_state), RELIABLE)
        self.create_subscription(WrenchStamped, '/uvms/wrench', self._guard(self.inputs.on_wrench),
                                 RELIABLE)
        self.rate_hz = float(scenario.rates[rate_key])
        self.last_tick = None
        self.cycle = 0               # computed (published) cycles so far
        self.period = 0.0
        self.create_timer(1.0 / self.rate_hz, self._on_timer)

    def _guard(self, handler):
        def callback(msg):
            problem = handler(msg)
            if problem and self.throttle.ready(problem.split(':')[0]):
                self.get_logger().warn(f'rejected input {problem} (counts {self.inputs.rejected})')
        return callback

    def rejected_total(self):
        """Plant-input messages rejected since start (all topics)."""
        return int(sum(self.inputs.rejected.values()))

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_timer(self):
        now = self.now_s()
        self.period = 0.0 if self.last_tick is None else now - self.last_tick
        self.last_tick = now
        wall0 = time.perf_counter()
        self.control_step(now, wall0)

    def control_step(self, now_s, wall0):
        raise NotImplementedError
