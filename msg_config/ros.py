"""rclpy side of the contract in :mod:`msg_config.interface`.

Nodes get their QoS profiles, message classes, lockstep tagging helpers and the
mapping between typed config sections and ROS parameters from here, so no
node spells a topic name, a type or a QoS setting itself.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import secrets
import struct
import typing
from collections import Counter
from typing import Any, Iterable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from msg_config import auth
from msg_config.config import ConfigError, flatten, from_mapping, to_mapping, unflatten
from msg_config.interface import (EXECUTORS, LOCKSTEP_TAG_PREFIX, QOS_PROFILES, SERVICES,
                                  TOPICS, make_tag, parse_any_tag, parse_tag)


SPIN_PERIOD_S = 0.25   # how soon a node process notices a shutdown with nothing to do


def init_for_command(args=None) -> None:
    """Initialise rclpy for a command that owns Ctrl-C (evolve, deploy): no rclpy signal handler.

    rclpy's SIGINT handler shuts the context down at once, from a thread of its
    own, while Python's KeyboardInterrupt is still on its way: the command's
    clean-up (its last spin, stopping its workers) then failed with "the given
    context is not valid" and Ctrl-C read as a failed evaluation (seen under
    load).  Without it, Ctrl-C is a KeyboardInterrupt and nothing else, and the
    command shuts rclpy down itself once its workers are stopped.  Does nothing
    if rclpy is already initialised.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    if not rclpy.ok():
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def run_nodes(*node_classes, args=None) -> int:
    """Run a node process (its main): init, spin the nodes in one executor, shut down cleanly.

    One class is a plain node (`ros2 run biped_sim sim`); several are composed in
    one process, like a ROS component container (evolution_manager.pair).  The
    executor is rclpy's EventsExecutor by default (``-p executor:=events``): it
    waits in C++ and keeps no wait set to rebuild per callback: measured here, 7.9x
    the SingleThreadedExecutor's round trips in a bare ping-pong and 1.6x a pair's
    control steps under physics v1 (docs/performance.md).  ``-p
    executor:=single_threaded`` is rclpy's classic one, kept for comparison and as a
    fallback.
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args if args is not None else sys.argv)
    executor = None
    nodes = []
    code = 0
    try:
        for cls in node_classes:
            nodes.append(cls())
        executor = make_executor(executor_choice(nodes))
        for node in nodes:
            executor.add_node(node)
        # spin_once in a loop, never spin(): the Jazzy EventsExecutor's spin() busy-waits
        # and does not return at shutdown (measured: 78 % of a core, SIGTERM ignored).
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (auth.SecretError, ConfigError) as exc:  # a clear refusal, not a traceback
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def declare_executor_parameter(node) -> None:
    """Declare the read-only ``executor`` parameter (before any on-set callback refuses it)."""
    node.declare_parameter("executor", EXECUTORS[0], ParameterDescriptor(
        description="the executor this node's process spins with: 'events' (rclpy's "
                    "EventsExecutor, fast) or 'single_threaded' (rclpy's classic one)",
        read_only=True))


def executor_choice(nodes) -> str:
    """Return the first node's ``executor`` parameter (ConfigError if it names none)."""
    value = nodes[0].get_parameter("executor").value
    if value not in EXECUTORS:
        raise ConfigError("ROS parameters", "executor", f"one of {', '.join(EXECUTORS)}", value)
    return value


def make_executor(kind: str):
    """Build the executor named ``kind`` (one of EXECUTORS)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def qos(profile_key: str) -> QoSProfile:
    spec = QOS_PROFILES[profile_key]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=(ReliabilityPolicy.RELIABLE if spec.reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
    )


def interface_class(type_name: str):
    """'std_msgs/msg/Float64MultiArray' -> the Python class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def topic(key: str) -> tuple[type, str, QoSProfile]:
    """(message class, name, QoS) for one of TOPICS."""
    endpoint = TOPICS[key]
    return interface_class(endpoint.type), endpoint.name, qos(endpoint.qos)


def keep_all(profile: QoSProfile) -> QoSProfile:
    """Return the same QoS keeping every sample until taken (history is not matched).

    For a reader of a latched topic (depth 1) that others can publish on too: a
    flood of forged samples must not push out the one genuine message, which is
    never re-sent (an episode summary, a worker's ack).
    """
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=profile.depth,
                      reliability=profile.reliability, durability=profile.durability)


def _quiet_events():
    # rclpy adds two QoS-event waitables (incompatible QoS / type) to every publisher
    # and subscription by default; rebuilding them into the wait set on every spin
    # was a large share of a lockstep step.  Our QoS come from one table, so the
    # incompatibility they would report cannot arise between our own nodes.
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    return (PublisherEventCallbacks(use_default_callbacks=False),
            SubscriptionEventCallbacks(use_default_callbacks=False))


def publisher(node, key: str):
    """Create a publisher for one of TOPICS, with its documented type and QoS."""
    msg_type, name, profile = topic(key)
    return node.create_publisher(msg_type, name, profile, event_callbacks=_quiet_events()[0])


def subscription(node, key: str, callback, serialized: bool = False):
    """Create a subscription to one of TOPICS, with its documented type and QoS.

    A lockstep reader keeps every sample until taken (history is not matched
    between the ends, so every publisher still matches): with KEEP_LAST, a
    flood from another publisher would push the peer's one message out of the
    queue again and again, and the episode would stall.  ``serialized``: the
    callback gets the message's CDR bytes (rclpy's raw subscription), for a
    reader that can drop most samples before decoding them
    (:func:`serialized_array_label`, :func:`decode`).
    """
    msg_type, name, profile = topic(key)
    if TOPICS[key].qos == "lockstep":
        profile = keep_all(profile)
    return node.create_subscription(msg_type, name, callback, profile,
                                    event_callbacks=_quiet_events()[1], raw=serialized)


def decode(msg_type: type, data: bytes):
    """Deserialize a ``msg_type`` message from its CDR bytes; None if they are not one."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, msg_type)
    except Exception:        # noqa: BLE001 - whatever a stranger's bytes make the rmw raise
        return None


CDR_LE = b"\x00\x01\x00\x00"     # encapsulation: plain CDR, little endian, no options


def serialized_array_label(data: bytes) -> str | None:
    """Read the first dimension label of a serialized Float64MultiArray without decoding it.

    Reads the plain little-endian CDR layout (what Fast DDS writes on x86-64:
    the header, the dimension count, then the first label as a length with its
    NUL and the bytes), so a reader can drop a sample whose tag is not the one it
    waits for at the cost of a bytes slice.  ``""`` for an array without
    dimensions; None when the bytes are in any other encoding or not a whole
    label, and then the caller decodes them (:func:`decode`) as usual.
    """
    if data[:4] != CDR_LE or len(data) < 8:
        return None
    if int.from_bytes(data[4:8], "little") == 0:
        return ""
    size = int.from_bytes(data[8:12], "little")
    end = 12 + size - 1
    if size < 1 or len(data) <= end or data[end] != 0:
        return None
    label = data[12:end]
    if b"\x00" in label:         # the decoder would stop at it: let it decide
        return None
    try:
        return label.decode("utf-8")
    except UnicodeDecodeError:
        return None


def service(key: str) -> tuple[type, str]:
    endpoint = SERVICES[key]
    return interface_class(endpoint.type), endpoint.name


# ------------------------------------------------------------------ tagged arrays

def tagged_array(values: Iterable[float], tag: str = "") -> Float64MultiArray:
    """Build a Float64MultiArray whose single dimension label carries the lockstep tag."""
    msg = Float64MultiArray()
    msg.data = [float(v) for v in values]
    msg.layout.dim = [MultiArrayDimension(label=tag, size=len(msg.data), stride=len(msg.data))]
    return msg


def array_tag(msg: Float64MultiArray) -> tuple[str, int] | None:
    """(episode_id, step) of a lockstep-tagged array, or None."""
    if not msg.layout.dim:
        return None
    return parse_tag(msg.layout.dim[0].label)


def array_step(msg: Float64MultiArray) -> tuple[str, int] | None:
    """(episode_id, step) of an array tagged in lockstep or in realtime, or None."""
    if not msg.layout.dim:
        return None
    return parse_any_tag(msg.layout.dim[0].label)


def lockstep_array(values: Iterable[float], episode_id: str, step: int,
                   prefix: str = LOCKSTEP_TAG_PREFIX,
                   secret: bytes | None = None) -> Float64MultiArray:
    """Build an observation array tagged with its episode and step (lockstep by default)."""
    return signed_array(values, make_tag(episode_id, step, prefix), secret, auth.OBSERVATION)


def signed_array(values: Iterable[float], tag: str, secret: bytes | None,
                 kind: str) -> Float64MultiArray:
    """Build a tagged array with its MAC (over kind, tag, values) in ``layout.dim[1].label``.

    The second dimension has size 1 (an n x 1 array: same values, same order), so
    tools that read the layout see the same data.  No secret: a plain tagged array.
    """
    msg = tagged_array(values, tag)
    if secret is not None:
        code = auth.mac(secret, kind, tag, _float_bytes(msg.data))
        msg.layout.dim.append(MultiArrayDimension(label=auth.MAC_LABEL + code, size=1, stride=1))
    return msg


def array_mac_ok(msg: Float64MultiArray, secret: bytes | None, kind: str) -> bool:
    """Whether a tagged array carries the MAC of its tag and values (always, with no secret)."""
    if secret is None:
        return True
    dims = msg.layout.dim
    if len(dims) < 2 or not dims[1].label.startswith(auth.MAC_LABEL):
        return False
    return auth.verify(secret, dims[1].label[len(auth.MAC_LABEL):], kind, dims[0].label,
                       _float_bytes(msg.data))


def _float_bytes(values) -> bytes:
    return struct.pack(f">{len(values)}d", *values)


def check_array(msg: Float64MultiArray, expected_length: int) -> str | None:
    """None if the array is usable, else why not (for the log)."""
    if len(msg.data) != expected_length:
        return f"expected {expected_length} values, got {len(msg.data)}"
    if not all(math.isfinite(v) for v in msg.data):
        return "values must be finite (got NaN or inf)"
    return None


# ---------------------------------------------------------- episode summary message

MAC_KEY = "mac"  # the last KeyValue of a signed DiagnosticStatus


def episode_status(summary: dict, secret: bytes | None = None) -> DiagnosticStatus:
    """Build the DiagnosticStatus of a finished episode; floats as repr to round-trip exactly."""
    status = DiagnosticStatus()
    status.level = DiagnosticStatus.OK
    status.name = "biped_episode"
    status.message = str(summary.get("reason", ""))
    status.values = [KeyValue(key=str(k), value=_status_text(v)) for k, v in summary.items()]
    return sign_status(status, secret, auth.SUMMARY)


def _status_text(value: Any) -> str:
    """Write a summary value as text: floats as repr, lists as JSON (both round-trip exactly)."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps([float(v) for v in value], allow_nan=False)
    return str(value)


def parse_episode_status(status: DiagnosticStatus) -> dict:
    """Inverse of :func:`episode_status`: numbers as int/float, lists of numbers as lists."""
    out: dict[str, Any] = {}
    for kv in status.values:
        if kv.key != MAC_KEY:
            out[kv.key] = _parse_scalar(kv.value)
    return out


def _status_bytes(status: DiagnosticStatus) -> bytes:
    pairs = [("message", status.message)] + [(kv.key, kv.value) for kv in status.values
                                             if kv.key != MAC_KEY]
    return auth.encode_pairs(pairs)


def sign_status(status: DiagnosticStatus, secret: bytes | None, kind: str) -> DiagnosticStatus:
    """Append the MAC of a status (name, message, values) as its last value; no secret: as is."""
    if secret is not None:
        code = auth.mac(secret, kind, status.name, _status_bytes(status))
        status.values.append(KeyValue(key=MAC_KEY, value=code))
    return status


def status_signature(status: DiagnosticStatus, secret: bytes | None, kind: str) -> str:
    """Check a MAC: 'valid', 'invalid', 'unsigned' (none) or 'unchecked' (no secret)."""
    given = [kv.value for kv in status.values if kv.key == MAC_KEY]
    if not given:
        return "unsigned"
    if secret is None:
        return "unchecked"
    ok = auth.verify(secret, given[-1], kind, status.name, _status_bytes(status))
    return "valid" if ok else "invalid"


def worker_status(role: str, values: dict, secret: bytes | None) -> DiagnosticStatus:
    """Build a worker's status message (the ``status`` topic): values as strings, signed."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=role, message="ready")
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return sign_status(status, secret, auth.STATUS)


def parse_worker_status(status: DiagnosticStatus) -> dict:
    """Return the values of a worker status (numbers as int), its role under ``role``."""
    return {"role": status.name, **parse_episode_status(status)}


def progress_step(values: dict, episode_id: str, last_step: int) -> int | None:
    """Return the step a sim's status reports for ``episode_id`` if past ``last_step``, else None.

    ``values`` is a parsed worker status; the sim reports its episode's step about
    every ``resend_period_s`` while it advances (the progress deadlines count from it).
    """
    step = values.get("step")
    if str(values.get("episode_id")) != episode_id or not isinstance(step, int) \
            or step <= last_step:
        return None
    return step


def _parse_scalar(text: str) -> Any:
    if text.startswith("["):   # a list of numbers (_status_text); anything else stays text
        try:
            values = json.loads(text)
        except ValueError:
            return text
        if isinstance(values, list) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in values):
            return [float(v) for v in values]
        return text
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


# ----------------------------------------------------- config sections <-> parameters

_NONE = ""  # the empty string stands for an unset Optional[str] (ROS parameters have no null)


def unset_value(hint, meta: dict) -> Any:
    """Return the parameter value that stands for None (unset) in an optional field.

    ROS parameters have no null.  An optional string is unset as ``""``; an
    optional number whose range excludes 0 (``stature``, ``body_mass``) is
    declared with its own type and unset as 0 (0.0 = the model's default);
    any other optional keeps a dynamically typed ``""``.
    """
    inner = _strip_optional(hint)
    if inner in (int, float) and _excludes_zero(meta):
        return inner(0)
    return _NONE


def _excludes_zero(meta: dict) -> bool:
    low, strict = meta.get("minimum"), meta.get("exclusive_minimum")
    return (low is not None and low > 0) or (strict is not None and strict >= 0)


def section_parameters(section_cls: type,
                       prefix: str) -> list[tuple[str, Any, ParameterDescriptor]]:
    """(name, default, descriptor) for every leaf field of a config dataclass.

    Every parameter is typed and has a value (``ros2 param dump`` needs one):
    an empty list is declared with its array type and ``[]`` (see
    :func:`declare_section`), an unset optional with :func:`unset_value`.
    """
    out = []
    for name, field, hint, default in _leaf_fields(section_cls, prefix):
        doc = field.metadata.get("doc", "")
        descriptor = ParameterDescriptor(name=name, description=doc)
        kind = _parameter_type(hint, name)
        value = _to_parameter_value(default)
        descriptor.type = kind
        if default is None:
            value = unset_value(hint, field.metadata)
            descriptor.description = (f"{doc} ({value!r} = unset, null in a config file: "
                                      "the default)")
            if value == _NONE and _strip_optional(hint) is not str:
                descriptor.type, descriptor.dynamic_typing = ParameterType.PARAMETER_NOT_SET, True
        _add_range(descriptor, field.metadata, hint, with_zero=default is None)
        out.append((name, value, descriptor))
    return out


def section_from_parameters(section_cls: type, prefix: str, values: dict[str, Any],
                            source: str = "ROS parameters"):
    """Rebuild a config dataclass from flat parameter values (validated, ConfigError)."""
    data = {}
    for name, field, hint, _default in _leaf_fields(section_cls, prefix):
        if name in values and values[name] is not None:  # None: typed but unset, keep the default
            value = _from_parameter_value(values[name], hint, field.metadata)
            data[name[len(prefix) + 1:] if prefix else name] = value
    return from_mapping(section_cls, unflatten(data), source=source, prefix=prefix)


def declare_section(node, section_cls: type, prefix: str) -> None:
    """Declare a config section's parameters on a node, each typed and with a value."""
    for name, default, descriptor in section_parameters(section_cls, prefix):
        if default == []:
            # rclpy infers no type from [] (a byte array): declare the array type,
            # then give it the empty value unless an override already set one.
            kind = Parameter.Type(descriptor.type)
            node.declare_parameter(name, kind, descriptor)
            if node.get_parameter_or(name).type_ == Parameter.Type.NOT_SET:
                node.set_parameters([Parameter(name, kind, [])])
        else:
            node.declare_parameter(name, default, descriptor)


def section_values(node, section_cls: type, prefix: str) -> dict[str, Any]:
    """Read the current values of a declared section's parameters (None: typed but unset)."""
    from rclpy.exceptions import ParameterUninitializedException
    values = {}
    for name, _default, _descriptor in section_parameters(section_cls, prefix):
        try:
            values[name] = node.get_parameter(name).value
        except ParameterUninitializedException:
            values[name] = None
    return values


def section_to_parameters(section: Any, prefix: str) -> dict[str, Any]:
    """Give a config section's values as parameter values (None as :func:`unset_value`)."""
    unset = {name: unset_value(hint, field.metadata)
             for name, field, hint, _default in _leaf_fields(type(section), prefix)}
    return {k: (unset.get(k, _NONE) if v is None else _to_parameter_value(v))
            for k, v in flatten(to_mapping(section), prefix).items()}


def _leaf_fields(cls: type, prefix: str):
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        name = f"{prefix}.{field.name}" if prefix else field.name
        hint = hints[field.name]
        if dataclasses.is_dataclass(hint):
            yield from _leaf_fields(hint, name)
            continue
        default = field.default
        if default is dataclasses.MISSING:
            default = (field.default_factory() if field.default_factory is not dataclasses.MISSING
                       else None)
        yield name, field, hint, to_mapping(default)


def _strip_optional(hint):
    args = typing.get_args(hint)
    if args and type(None) in args:
        inner = [a for a in args if a is not type(None)]
        return inner[0] if len(inner) == 1 else hint
    return hint


def _parameter_type(hint, name: str) -> int:
    hint = _strip_optional(hint)
    scalar = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
              float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
    if hint in scalar:
        return scalar[hint]
    if typing.get_origin(hint) in (list, tuple):
        item = typing.get_args(hint)[0] if typing.get_args(hint) else float
        arrays = {bool: ParameterType.PARAMETER_BOOL_ARRAY,
                  int: ParameterType.PARAMETER_INTEGER_ARRAY,
                  float: ParameterType.PARAMETER_DOUBLE_ARRAY,
                  str: ParameterType.PARAMETER_STRING_ARRAY}
        if item in arrays:
            return arrays[item]
    raise ConfigError("ROS parameters", name, "a bool, int, float, str or list of them", str(hint))


def _add_range(descriptor: ParameterDescriptor, meta: dict, hint, with_zero: bool) -> None:
    low = meta.get("minimum")
    if low is None:
        low = meta.get("exclusive_minimum")
    if with_zero and low is not None:
        low = min(low, 0)  # 0 stands for unset (unset_value)
    high = meta.get("maximum")
    if low is None and high is None:
        return
    hint = _strip_optional(hint)
    if hint is int:
        descriptor.integer_range = [IntegerRange(
            from_value=int(low) if low is not None else -(2 ** 62),
            to_value=int(high) if high is not None else 2 ** 62, step=0)]
    elif hint is float:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(low) if low is not None else -1e300,
            to_value=float(high) if high is not None else 1e300, step=0.0)]
    if meta.get("choices"):
        descriptor.additional_constraints = f"one of {list(meta['choices'])}"


def _to_parameter_value(value: Any) -> Any:
    if value is None:
        return _NONE
    if isinstance(value, tuple):
        return list(value)
    return value


def _from_parameter_value(value: Any, hint, meta: dict) -> Any:
    if type(None) in typing.get_args(hint):
        unset = unset_value(hint, meta)
        if type(value) is type(unset) and value == unset:
            return None
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return list(value)
    return value


# ------------------------------------------------- authenticated settings and status

AUTH_PARAMETER = "auth"  # "<counter>:<MAC>" of a settings change, written by the manager
AUTH_REFUSAL = "auth: "  # the reason of every refusal for lack of authorization starts so


def parameter_list(values: dict) -> list[Parameter]:
    """Parameters of flat values (rclpy types [] as a byte array: empty lists are strings)."""
    return [Parameter(name, Parameter.Type.STRING_ARRAY, []) if value == []
            else Parameter(name, value=value) for name, value in values.items()]


def _plain(value: Any) -> Any:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        return value
    return list(value)


def _parameter_bytes(params: Iterable[Parameter]) -> bytes:
    # As the receiver sees them: name, type and value, sorted by name, without `auth`.
    shown = sorted((p.name, f"{p.type_.value}:{json.dumps(_plain(p.value))}") for p in params
                   if p.name != AUTH_PARAMETER)
    return auth.encode_pairs(shown)


def signed_parameters(values: dict, secret: bytes | None, instance: str,
                      counter: int) -> list[Parameter]:
    """Build a settings change for one worker instance: the values and their `auth`.

    The MAC covers the receiving instance and the counter, so a change recorded on the
    wire cannot be replayed (counters only go up) nor sent to another process.
    """
    params = [Parameter.from_parameter_msg(p.to_parameter_msg()) for p in parameter_list(values)]
    code = (auth.mac(secret, auth.PARAMETERS, f"{instance}:{counter}", _parameter_bytes(params))
            if secret is not None else "")
    return params + [Parameter(AUTH_PARAMETER, value=f"{counter}:{code}")]


def authorize_parameters(params: list[Parameter], secret: bytes | None, instance: str,
                         last_counter: int) -> tuple[str, int | None]:
    """('', counter) when a set may go ahead, else (why, None); no secret: any set may."""
    given = next((p.value for p in params if p.name == AUTH_PARAMETER), None)
    counter_text, _sep, code = str(given or "").partition(":")
    counter = int(counter_text) if counter_text.isdigit() else None
    if secret is None:
        return "", counter
    if given is None:
        return (AUTH_REFUSAL + "this worker takes settings only from the manager that "
                "holds its secret"), None
    if counter is None or counter <= last_counter:
        return AUTH_REFUSAL + "a replayed or out-of-order settings change", None
    if not auth.verify(secret, code, auth.PARAMETERS, f"{instance}:{counter}",
                       _parameter_bytes(params)):
        return (AUTH_REFUSAL + "wrong MAC (another secret, or meant for another instance "
                "of this worker)"), None
    return "", counter


class WorkerAuth:
    """A worker node's secret, instance id, settings authorization, status and reject counts.

    The node calls :meth:`authorize` first in its on-set callback, :meth:`applied`
    last in its post-set callback, and :meth:`reject` for every message it does
    not take: rejects are counted per reason and logged as one summary at most
    every ``report_period_s``, never one log call per message (a flood would
    otherwise cost a log call per message).
    """

    def __init__(self, node, role: str):
        node.declare_parameter("secret_file", "", ParameterDescriptor(
            description="file holding this pair's secret (mode 0600, shared with the manager): "
                        "lockstep messages and settings changes are then authenticated; empty: "
                        "the secret the manager gave a spawned worker, or none (no "
                        "authentication, as for a sim and a brain started by hand)",
            read_only=True))
        node.declare_parameter(AUTH_PARAMETER, "", ParameterDescriptor(
            description="counter:MAC of a settings change, written by the manager that "
                        "started this worker (ignored without a secret)"))
        node.declare_parameter("report_period_s", 5.0, ParameterDescriptor(
            description="log rejected messages as one summary at most this often", read_only=True))
        self.node, self.role = node, role
        self.secret = auth.load_secret(node.get_parameter("secret_file").value)
        self.instance = secrets.token_hex(8)   # fresh per process: acks name who applied
        self.applied_counter = 0
        self.rejects: Counter = Counter()       # totals since start-up, per reason
        self._reported: Counter = Counter()
        self._pub = None

    def start(self) -> None:
        """Publish the ready signal, and report rejects from now on."""
        self._pub = publisher(self.node, "status")
        period = float(self.node.get_parameter("report_period_s").value)
        self.node.create_timer(period, self.report)
        self.publish_status()
        if self.secret is None:
            self.node.get_logger().info(
                "no secret: lockstep messages and settings are not authenticated")

    def authorize(self, params) -> SetParametersResult:
        """Refuse a set that the manager holding this worker's secret did not sign."""
        why, _counter = authorize_parameters(params, self.secret, self.instance,
                                             self.applied_counter)
        return SetParametersResult(successful=not why, reason=why)

    def applied(self, params) -> None:
        """Record an authorized change and acknowledge it on the status topic."""
        _why, counter = authorize_parameters(params, None, self.instance, 0)
        if counter is not None:
            self.applied_counter = max(self.applied_counter, counter)
            self.publish_status()

    def reject(self, reason: str) -> None:
        self.rejects[reason] += 1

    def report(self) -> None:
        """Log (one line) and publish the reject counts if they changed since the last report."""
        if self.rejects == self._reported:
            return
        new = self.rejects - self._reported
        self._reported = Counter(self.rejects)
        self.node.get_logger().warning(
            "rejected messages since the last report: "
            + ", ".join(f"{reason} {count}" for reason, count in sorted(new.items())))
        self.publish_status()

    def publish_status(self, progress: dict | None = None) -> None:
        """Publish who this node is, what it applied, its rejects and any ``progress``."""
        values = {"instance": self.instance, "pid": os.getpid(),
                  "applied": self.applied_counter,
                  **{f"rejected.{k}": v for k, v in sorted(self.rejects.items())},
                  **(progress or {})}
        self._pub.publish(worker_status(self.role, values, self.secret))
