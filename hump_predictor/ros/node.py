"""hump_predictor_node: the ROS 2 adapter around the prediction service.

It wraps :class:`~hump_predictor.service.predictor.Predictor`.

Callbacks convert a message to core values, call the predictor, and convert
the result back; nothing else happens here.  The node is a managed (lifecycle)
node: while it is not active every callback returns at once, because rclpy
delivers subscription callbacks to inactive lifecycle nodes.  The one exception is
``track_occupancy``: a report is the state of a track, not an event, and the
transient-local topic delivers the last report of every track once, right after
configure; so reports are taken from configure on, while inactive too (nothing is
published from them).
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import (
    ReleaseEvent,
    SpeedEnvelope,
    SpeedMeasurement,
    TrackOccupancy,
    WindObservation,
)
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from hump_predictor.checks import InputError
from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    TOPICS,
    WIND_TYPE,
    diagnostics_to_message,
    measurement_from_msg,
    occupancy_from_msg,
    release_from_msg,
    to_message,
    wind_from_msg,
)
from hump_predictor.params.config import PredictorConfig, check_value, with_calibration_file
from hump_predictor.params.declarations import (
    DEFAULT_SEASONS,
    Kind,
    ParameterSpec,
    parameter_table,
)
from hump_predictor.params.season import load_season_file
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.ros.qos import PROFILES
from hump_predictor.security.checks import diagnostic_counts
from hump_predictor.security.endpoints import node_keys
from hump_predictor.service.diagnostics import security_report
from hump_predictor.service.predictor import Predictor

NODE_NAME = "hump_predictor"
EXIT_BAD_PARAMETERS = 2
DIAGNOSTICS_PERIOD_S = 1.0

_TYPES = {
    Kind.BOOL: ParameterType.PARAMETER_BOOL,
    Kind.INT: ParameterType.PARAMETER_INTEGER,
    Kind.FLOAT: ParameterType.PARAMETER_DOUBLE,
    Kind.STR: ParameterType.PARAMETER_STRING,
    Kind.FLOAT_ARRAY: ParameterType.PARAMETER_DOUBLE_ARRAY,
    Kind.STR_ARRAY: ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of one declared parameter (description, type, range)."""
    desc = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind],
        description=spec.documentation,
        read_only=spec.read_only,
    )
    low, high = spec.low, spec.high
    if low is None or high is None:  # booleans and strings
        return desc
    if spec.kind is Kind.FLOAT:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(low), to_value=float(high))
        ]
    elif spec.kind is Kind.INT:
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high))]
    return desc


class HumpPredictorNode(LifecycleNode):
    """Subscribes to wind, releases, measured speeds and track occupancy; publishes envelopes
    and diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        seasons = self._declare_seasons()
        self._table = parameter_table(seasons)
        for spec in self._table.values():
            if spec.name != "calibration.seasons":
                self._declare(spec)
        # raises InputError with the parameter's name (for yard.file and calibration.file: the
        # file's element, its value and unit): the node refuses to start
        declared = {name: self.get_parameter(name).value for name in self._table}
        values = with_calibration_file(declared)
        self._config = PredictorConfig.from_parameters(values)
        # the season file's values are in force: the parameters say so (before the callbacks,
        # which would refuse them on a locked node)
        self.set_parameters(
            [Parameter(k, value=v) for k, v in values.items() if v != declared.get(k)]
        )
        # raises InputError naming the key file and its mode, or the empty parameter
        self._verifier, self._signer = node_keys(self._config.security)
        self._lifecycle_refused = 0
        if not self._config.lifecycle.external_control:
            # the change_state service stays (get_state too), but refuses every request;
            # autostart and shutdown call the state machine directly, not the service
            self._service_change_state.callback = self._refuse_transition
        self._pending: PredictorConfig | None = None
        self._predictor: Predictor | None = None
        self._active = False
        self._entities: list = []
        self._envelope_pub: Any = None  # lifecycle publishers while configured
        self._diagnostics_pub: Any = None
        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # -- lifecycle.external_control ---------------------------------------------------------
    def _refuse_transition(self, request: Any, response: Any) -> Any:
        """The change_state service with ``lifecycle.external_control: false``: refuses and
        counts every request (``lifecycle_refused`` in the security diagnostics)."""
        self._lifecycle_refused += 1
        transition = request.transition.label or str(request.transition.id)
        self.get_logger().warning(
            f"lifecycle transition {transition!r} refused: lifecycle.external_control is false"
        )
        response.success = False
        return response

    # -- parameters ------------------------------------------------------------------------
    def _declare_seasons(self) -> list[str]:
        spec = parameter_table(DEFAULT_SEASONS)["calibration.seasons"]
        self._declare(spec)
        return list(self.get_parameter(spec.name).value)

    def _declare(self, spec: ParameterSpec) -> None:
        try:
            self.declare_parameter(spec.name, spec.default, descriptor(spec))
        except Exception as err:  # wrong type or out of range in the parameter file
            raise _startup_error(spec, _override_of(self, spec.name), err) from None

    def _pre_set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        """Accept 18 for a double, and expand calibration.file into its season's values.

        Never raises: rclpy runs this inside its parameter service, where an exception
        would end the node.  Anything it cannot make sense of goes on unchanged, for
        rclpy's type checks and ``_on_set_parameters`` to refuse with a reason.
        """
        try:
            return self._expand(parameters)
        except Exception:  # a hostile batch (a list for a path, ...): refused later
            return parameters

    def _expand(self, parameters: list[Parameter]) -> list[Parameter]:
        out = []
        for p in parameters:
            spec = self._table.get(p.name)
            if spec and spec.kind is Kind.FLOAT and p.type_ == Parameter.Type.INTEGER:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            elif (
                spec and spec.kind is Kind.FLOAT_ARRAY and p.type_ == Parameter.Type.INTEGER_ARRAY
            ):
                p = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
            out.append(p)
        named = {p.name for p in out}
        for p in parameters:
            if (
                p.name == "calibration.file"
                and isinstance(p.value, str)
                and p.value
                and not self._config.calibration.locked
            ):
                try:
                    calibration = load_season_file(p.value)
                except InputError:
                    continue  # _on_set_parameters rejects the batch with the reason
                out.extend(
                    Parameter(k, value=v)
                    for k, v in calibration.as_parameters().items()
                    if k not in named and k in self._table
                )
        return out

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the whole batch; on success it takes effect from the next release."""
        try:
            changes = {p.name: p.value for p in parameters}
            base = self._pending or self._config
            pending = base.updated(changes)  # read-only and lock checks before any file is read
            path = changes.get("calibration.file")
            if path:
                load_season_file(path)
            self._pending = pending
            return SetParametersResult(successful=True)
        except InputError as err:
            return SetParametersResult(successful=False, reason=str(err))
        except Exception as err:  # never let a bad batch take the node down
            return SetParametersResult(successful=False, reason=f"{type(err).__name__}: {err}")

    def _apply_pending(self) -> None:
        """Put an accepted parameter batch in force (between events, never during one)."""
        if self._pending is not None:
            self._config, self._pending = self._pending, None
            if self._predictor is not None:
                self._predictor.reconfigure(self._config)

    # -- lifecycle -------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._apply_pending()
        self._predictor = Predictor(self._config, self._now_s())
        self._envelope_pub = self.create_lifecycle_publisher(
            SpeedEnvelope, TOPICS["envelope"], PROFILES["envelope"]
        )
        self._diagnostics_pub = self.create_lifecycle_publisher(
            DiagnosticArray, TOPICS["diagnostics"], PROFILES["diagnostics"]
        )
        self._entities = [
            self.create_subscription(
                WindObservation,
                TOPICS["wind"],
                self._guarded(self._verified(WIND_TYPE, self._on_wind)),
                PROFILES["wind"],
            ),
            self.create_subscription(
                ReleaseEvent,
                TOPICS["release"],
                self._guarded(self._verified(RELEASE_TYPE, self._on_release)),
                PROFILES["release"],
            ),
            self.create_subscription(
                SpeedMeasurement,
                TOPICS["measured_speed"],
                self._guarded(self._verified(MEASUREMENT_TYPE, self._on_measurement)),
                PROFILES["measured_speed"],
            ),
            # transient local: after a restart the last report of every track comes again
            self.create_subscription(
                TrackOccupancy,
                TOPICS["track_occupancy"],
                self._guarded(
                    self._verified(OCCUPANCY_TYPE, self._on_occupancy), while_inactive=True
                ),
                PROFILES["track_occupancy"],
            ),
            self.create_timer(DIAGNOSTICS_PERIOD_S, self._guarded(self._publish_diagnostics)),
        ]
        yard = self._config.yard
        self.get_logger().info(
            f"configured: yard {yard.name!r} with {len(yard.tracks)} tracks, "
            f"{self._config.ensemble.samples} samples, season "
            f"{self._config.calibration.active.season} "
            f"({self._config.calibration.active.calibration_id})"
        )
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = True
        self.get_logger().info("active")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self.get_logger().info("inactive: no envelopes, no diagnostics")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        for entity in self._entities:
            if hasattr(entity, "cancel"):
                entity.cancel()
                self.destroy_timer(entity)
            else:
                self.destroy_subscription(entity)
        self._entities = []
        for pub in (self._envelope_pub, self._diagnostics_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._envelope_pub = self._diagnostics_pub = None
        self._predictor = None

    # -- callbacks -------------------------------------------------------------------------
    def _guarded(
        self, callback: Callable[..., None], while_inactive: bool = False
    ) -> Callable[..., None]:
        """Gate on the active state (or, ``while_inactive``, on being configured), apply
        accepted parameters, and never raise."""

        def run(*args: object) -> None:
            if not (self._active or while_inactive) or self._predictor is None:
                return
            try:
                self._apply_pending()
                callback(*args)
            except Exception:  # an exception must never kill the node: count and log it
                self._predictor.counters["callback_exceptions"] += 1
                self.get_logger().error(f"callback failed:\n{traceback.format_exc()}")

        return run

    def _verified(self, msgtype: str, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """Use a message only if it passes the security checks (each decision is counted)."""

        def run(msg: Any) -> None:
            verdict = self._verifier.check(msg, msgtype, self._now_s())
            if verdict.accepted:
                callback(msg)
            else:
                self.get_logger().debug(
                    f"{msgtype} from {verdict.auth.source_id!r} refused: {verdict.refusal}"
                )

        return run

    def _sealed(self, msg: SpeedEnvelope) -> SpeedEnvelope:
        """The envelope signed with the node's key (unsigned without one)."""
        return msg if self._signer is None else self._signer.sign(msg, ENVELOPE_TYPE, MESSAGES)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _running(self) -> Predictor:
        """The predictor of a callback (``_guarded`` runs none without one)."""
        if self._predictor is None:
            raise RuntimeError("callback while not configured")
        return self._predictor

    def _on_wind(self, msg: WindObservation) -> None:
        reason = self._running().on_wind(wind_from_msg(msg), self._now_s())
        if reason:
            self.get_logger().debug(f"wind sample rejected: {reason}")

    def _on_release(self, msg: ReleaseEvent) -> None:
        release = release_from_msg(msg)
        outcome = self._running().on_release(release, self._now_s())
        if outcome.envelope is not None:
            self._envelope_pub.publish(self._sealed(to_message(outcome.envelope, MESSAGES)))
        elif outcome.rejected:
            self.get_logger().warning(
                f"release (sequence {release.sequence}) rejected, {outcome.rejected}: "
                f"{outcome.detail}"
            )
        else:
            self.get_logger().error(
                f"no envelope for release {release.cut_id!r}: {'; '.join(outcome.problems)}; "
                f"inputs {release}"
            )

    def _on_measurement(self, msg: SpeedMeasurement) -> None:
        outcome = self._running().on_measurement(measurement_from_msg(msg), self._now_s())
        if outcome.updated is not None:
            self._envelope_pub.publish(self._sealed(to_message(outcome.updated, MESSAGES)))
        if outcome.rejected:
            self.get_logger().debug(
                f"measurement not scored, {outcome.rejected}: {outcome.detail}"
            )

    def _on_occupancy(self, msg: TrackOccupancy) -> None:
        report = occupancy_from_msg(msg)
        reason = self._running().on_occupancy(report, self._now_s())
        if reason:
            self.get_logger().debug(f"occupancy of track {report.track!r} rejected: {reason}")

    def _publish_diagnostics(self) -> None:
        now = self._now_s()
        reports = [
            *self._running().diagnostics(now),
            security_report(
                {
                    **diagnostic_counts(self._verifier),
                    "lifecycle_refused": self._lifecycle_refused,
                },
                self._config.security.require_authentication,
                self._signer is not None,
            ),
        ]
        self._diagnostics_pub.publish(
            diagnostics_to_message(
                reports, now, NODE_NAME, self.get_fully_qualified_name(), MESSAGES
            )
        )


def _startup_error(spec: ParameterSpec, value: object, err: Exception) -> InputError:
    """The clearest reason a parameter-file value was refused at start-up."""
    span = f" in [{spec.low:g}, {spec.high:g}] {spec.unit}" if spec.low is not None else ""
    if spec.kind is Kind.FLOAT and isinstance(value, int) and not isinstance(value, bool):
        return InputError(
            spec.name,
            value,
            spec.unit,
            f"a floating-point number{span}: write {value}.0 (ROS 2 reads {value} as an integer)",
        )
    try:
        check_value(spec, value)
    except InputError as ours:
        return ours
    return InputError(spec.name, value, spec.unit, f"a {spec.kind}{span} ({err})")


def _override_of(node: LifecycleNode, name: str) -> object:
    """The value the parameter file gave (rclpy keeps it in a private dict)."""
    override = getattr(node, "_parameter_overrides", {}).get(name)
    return None if override is None else override.value


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until Ctrl-C or SIGTERM; exit 0, or 2 on a bad parameter or yard file."""
    rclpy.init(args=list(sys.argv if argv is None else argv))
    node = None
    try:
        try:
            node = HumpPredictorNode()
        except InputError as err:
            print(f"hump_predictor_node: refusing to start: {err}", file=sys.stderr)
            return EXIT_BAD_PARAMETERS
        if node.get_parameter("autostart").value:
            node.trigger_configure()
            node.trigger_activate()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
