"""The sans-IO RTDE connections: a client and a server driven against each other in memory,
client-side validation, reply matching, fragmentation and malformed input."""

from __future__ import annotations

import struct
from collections.abc import Iterable
from typing import Any

import pytest

from urwire.errors import (
    REGISTER_HINT,
    FieldInUseError,
    FieldNotAvailableError,
    FieldNotFoundError,
    InvalidValueError,
    LocalProtocolError,
    RemoteProtocolError,
    SetupError,
    UnknownFieldError,
)
from urwire.rtde import fields as catalog
from urwire.rtde.packets import (
    ControllerVersionReply,
    GetControllerVersion,
    MessageLevel,
    OutputData,
    PackageType,
    Pause,
    PauseReply,
    ProtocolVersionReply,
    Reply,
    RequestProtocolVersion,
    SetupInputs,
    SetupInputsReply,
    SetupOutputs,
    SetupOutputsReply,
    Start,
    StartReply,
    TextMessage,
    encode_reply,
    encode_request,
    frame,
)
from urwire.rtde.protocol import (
    NEED_DATA,
    ClientConnection,
    ControllerVersionReceived,
    InputsConfigured,
    InputsReceived,
    OutputsConfigured,
    Paused,
    ProtocolVersionAccepted,
    ServerConnection,
    Started,
)
from urwire.rtde.recipe import DataPackage, InputRecipe, OutputRecipe
from urwire.rtde.types import IN_USE, NOT_FOUND
from urwire.version import ControllerVersion

E_SERIES = ControllerVersion(5, 24, 0, 0)
CB3 = ControllerVersion(3, 15, 8, 0)

OUTPUTS = [
    "timestamp",
    "actual_q",
    "robot_mode",
    "actual_digital_input_bits",
    "output_bit_register_64",
    "joint_mode",
]
INPUT_RECIPES = [
    ["input_int_register_24", "input_double_register_24"],
    [
        "standard_digital_output_mask",
        "standard_digital_output",
        "speed_slider_mask",
        "speed_slider_fraction",
    ],
    ["input_int_register_24", "input_bit_register_64", "external_force_torque"],  # reuses _24
]
INPUT_VALUES: list[dict[str, Any]] = [
    {"input_int_register_24": -5, "input_double_register_24": 2.5},
    {
        "standard_digital_output_mask": 3,
        "standard_digital_output": 1,
        "speed_slider_mask": 1,
        "speed_slider_fraction": 0.5,
    },
    {
        "input_int_register_24": 2**31 - 1,
        "input_bit_register_64": True,
        "external_force_torque": (1.0, 2.0, 3.0, 0.1, 0.2, 0.3),
    },
]


def output_values(step: int) -> list[Any]:
    return [
        40.0 + 0.002 * step,
        *(0.1 * step + i for i in range(6)),
        7,
        1 << step,
        step % 2 == 1,
        253,
        253,
        253,
        253,
        253,
        253,
    ]


def drain(conn: ClientConnection | ServerConnection) -> list[Any]:
    events = []
    while (event := conn.next_event()) is not NEED_DATA:
        events.append(event)
    return events


def catalog_types(names: Iterable[str], direction: catalog.Direction) -> tuple[str, ...]:
    table = catalog.INPUTS if direction == "in" else catalog.OUTPUTS
    return tuple(table[name].type if name in table else NOT_FOUND for name in names)


class Link:
    """A client and a server wired together in memory, with a minimal controller's answers."""

    def __init__(self) -> None:
        self.client = ClientConnection()
        self.server = ServerConnection()
        self.next_input_id = 1

    def to_server(self, data: bytes) -> list[Any]:
        self.server.receive_data(data)
        return drain(self.server)

    def to_client(self, data: bytes) -> list[Any]:
        self.client.receive_data(data)
        return drain(self.client)

    def answer(self, event: Any, version: ControllerVersion = E_SERIES) -> bytes:
        server = self.server
        if isinstance(event, RequestProtocolVersion):
            return server.send(ProtocolVersionReply(event.version in (1, 2)))
        if isinstance(event, GetControllerVersion):
            return server.send(ControllerVersionReply(version))
        if isinstance(event, SetupOutputs):
            return server.send(SetupOutputsReply(1, catalog_types(event.names, "out")))
        if isinstance(event, SetupInputs):
            types = catalog_types(event.names, "in")
            recipe_id = 0 if NOT_FOUND in types else self.next_input_id
            self.next_input_id += recipe_id != 0
            return server.send(SetupInputsReply(recipe_id, types))
        if isinstance(event, Start):
            return server.send(StartReply(True))
        if isinstance(event, Pause):
            return server.send(PauseReply(True))
        raise AssertionError(f"no answer for {event!r}")

    def exchange(self, data: bytes, version: ControllerVersion = E_SERIES) -> Any:
        """Send one request, let the controller answer it, return the client's one event."""
        [request] = self.to_server(data)
        [event] = self.to_client(self.answer(request, version))
        return event


def summary(event: Any) -> Any:
    """A value-comparable form of an event (recipes compare by identity)."""
    if isinstance(event, DataPackage):
        return ("data", event.recipe.names, event.values)
    if isinstance(event, OutputsConfigured | InputsConfigured):
        recipe = event.recipe
        return (
            type(event).__name__,
            event.names,
            event.types,
            None if recipe is None else (recipe.names, recipe.types, recipe.recipe_id),
        )
    if isinstance(event, InputsReceived):
        return ("inputs", event.recipe.recipe_id, event.package.values)
    return event


# Full sessions ---------------------------------------------------------------------------------


def set_up(link: Link, protocol_version: int) -> tuple[OutputRecipe, list[InputRecipe]]:
    client, server = link.client, link.server
    if protocol_version == 2:
        [request] = link.to_server(client.request_protocol_version(2))
        assert request == RequestProtocolVersion(2)
        [event] = link.to_client(link.answer(request))
        assert event == ProtocolVersionAccepted(2, True)
    assert client.protocol_version == server.protocol_version == protocol_version

    [request] = link.to_server(client.get_controller_version())
    assert request == GetControllerVersion()
    [event] = link.to_client(link.answer(request))
    assert event == ControllerVersionReceived(E_SERIES)
    assert client.controller_version == E_SERIES

    [request] = link.to_server(client.setup_outputs(OUTPUTS, 250))
    assert request == SetupOutputs(tuple(OUTPUTS), 250.0 if protocol_version == 2 else None)
    [event] = link.to_client(link.answer(request))
    assert isinstance(event, OutputsConfigured)
    assert event.types == ("DOUBLE", "VECTOR6D", "INT32", "UINT64", "BOOL", "VECTOR6INT32")
    output = event.raise_for_failure()
    assert client.output_recipe is output
    assert output.names == tuple(OUTPUTS)
    assert output.recipe_id == (1 if protocol_version == 2 else None)
    assert server.output_recipe is not None
    assert server.output_recipe.names == tuple(OUTPUTS)

    inputs = []
    for expected_id, names in enumerate(INPUT_RECIPES, start=1):
        [request] = link.to_server(client.setup_inputs(names))
        assert request == SetupInputs(tuple(names))
        [event] = link.to_client(link.answer(request))
        assert isinstance(event, InputsConfigured)
        recipe = event.raise_for_failure()
        assert recipe.recipe_id == event.recipe_id == expected_id
        assert client.input_recipes[expected_id] is recipe
        assert server.input_recipes[expected_id].names == tuple(names)
        inputs.append(recipe)
    assert not client.awaiting_reply()
    return output, inputs


@pytest.mark.parametrize("protocol_version", [1, 2])
def test_full_session(protocol_version: int) -> None:
    link = Link()
    client, server = link.client, link.server
    output, inputs = set_up(link, protocol_version)

    assert link.exchange(client.start()) == Started(True)
    assert client.started and server.streaming

    # output data, one package per read and several in one read
    for step in range(3):
        data = server.encode_outputs(output_values(step))
        id_bytes = 1 if protocol_version == 2 else 0
        assert len(data) == 3 + id_bytes + 8 + 48 + 4 + 8 + 1 + 24
        assert data[3 : 3 + id_bytes] == b"\x01" * id_bytes
        [package] = link.to_client(data)
        assert isinstance(package, DataPackage)
        assert package.recipe is output
        expected = output_values(step)
        assert package.timestamp == expected[0]
        assert package.actual_q == tuple(expected[1:7])
        assert package.actual_digital_input_bits == 1 << step
        assert package.output_bit_register_64 is (step % 2 == 1)
        assert package.joint_mode == (253,) * 6
    burst = b"".join(server.encode_outputs(output_values(step)) for step in range(10, 15))
    packages = link.to_client(burst)
    assert [p.timestamp for p in packages] == [output_values(s)[0] for s in range(10, 15)]

    # inputs, decoded on the server side
    for recipe, values in zip(inputs, INPUT_VALUES, strict=True):
        [received] = link.to_server(client.send_inputs(recipe, values))
        assert isinstance(received, InputsReceived)
        assert received.recipe is server.input_recipes[recipe.recipe_id or 0]
        assert received.package.recipe_id == recipe.recipe_id
        assert received.package.to_dict() == values

    # text messages both ways; the controller's v1 messages carry no source
    [said] = link.to_server(client.send_message("hello controller", "tests", MessageLevel.WARNING))
    assert said == TextMessage("hello controller", "tests", MessageLevel.WARNING)
    [heard] = link.to_client(server.text_message("hello client", "sim", MessageLevel.ERROR))
    source = "sim" if protocol_version == 2 else ""
    assert heard == TextMessage("hello client", source, MessageLevel.ERROR)

    assert link.exchange(client.pause()) == Paused(True)
    assert not client.started and not server.streaming
    assert not client.awaiting_reply()
    assert client.pending_bytes == 0


def test_refused_protocol_version_keeps_v1() -> None:
    link = Link()
    [request] = link.to_server(link.client.request_protocol_version(3))
    assert request == RequestProtocolVersion(3)
    [event] = link.to_client(link.answer(request))
    assert event == ProtocolVersionAccepted(3, False)
    assert link.client.protocol_version == link.server.protocol_version == 1
    assert link.exchange(link.client.request_protocol_version(1)) == ProtocolVersionAccepted(
        1, True
    )


def test_v1_wire_format_of_setup_and_data() -> None:
    link = Link()
    client, server = link.client, link.server
    data = client.setup_outputs(["timestamp", "actual_q"], 125)
    assert data == frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, b"timestamp,actual_q")
    [request] = link.to_server(data)
    reply = link.answer(request)
    assert reply == frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, b"DOUBLE,VECTOR6D")
    [event] = link.to_client(reply)
    assert event.recipe.recipe_id is None
    package = server.encode_outputs([1.5, 1, 2, 3, 4, 5, 6])
    assert package == frame(PackageType.DATA_PACKAGE, struct.pack(">7d", 1.5, 1, 2, 3, 4, 5, 6))
    assert link.to_client(package)[0].actual_q == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def test_output_data_helper_frames_field_bytes() -> None:
    link = Link()
    set_up(link, 2)
    fields = link.server.output_recipe.encode(output_values(0))[1:]  # type: ignore[union-attr]
    [package] = link.to_client(link.server.output_data(fields, 1))
    assert package.timestamp == 40.0


# Setup failures --------------------------------------------------------------------------------


def test_not_found_outputs_name_every_offending_field() -> None:
    link = Link()
    link.to_server(link.client.setup_outputs(["timestamp", "actual_q", "actual_qd"]))
    reply = link.server.send(SetupOutputsReply(1, ("DOUBLE", NOT_FOUND, NOT_FOUND)))
    [event] = link.to_client(reply)
    assert isinstance(event, OutputsConfigured)
    assert event.recipe is None
    with pytest.raises(FieldNotFoundError, match=r"NOT_FOUND.*actual_q, actual_qd") as info:
        event.raise_for_failure()
    assert info.value.fields == ("actual_q", "actual_qd")
    assert link.client.output_recipe is None
    assert link.server.output_recipe is None


def test_not_found_outputs_keep_the_previous_recipe() -> None:
    link = Link()
    output, _ = set_up(link, 2)
    link.to_server(link.client.setup_outputs(["timestamp"]))
    [event] = link.to_client(link.server.send(SetupOutputsReply(1, (NOT_FOUND,))))
    assert event.recipe is None
    assert link.client.output_recipe is output
    assert link.server.output_recipe is not None
    assert link.server.output_recipe.names == tuple(OUTPUTS)


def test_server_treats_v2_output_recipe_id_0_as_refused() -> None:
    link = Link()
    set_up(link, 2)
    link.to_server(link.client.setup_outputs(["timestamp"], 100))
    link.to_client(link.server.send(SetupOutputsReply(0, ("DOUBLE",))))
    assert link.server.output_recipe is not None
    assert link.server.output_recipe.names == tuple(OUTPUTS)


def test_not_found_inputs() -> None:
    link = Link()
    names = ["input_int_register_24", "input_int_register_25", "speed_slider_fraction"]
    link.to_server(link.client.setup_inputs(names))
    [event] = link.to_client(link.server.send(SetupInputsReply(0, (NOT_FOUND, "INT32", NOT_FOUND))))
    assert isinstance(event, InputsConfigured)
    assert event.recipe is None
    with pytest.raises(FieldNotFoundError) as info:
        event.raise_for_failure()
    assert info.value.fields == ("input_int_register_24", "speed_slider_fraction")
    assert "input_int_register_24, speed_slider_fraction" in str(info.value)
    assert link.client.input_recipes == {} and link.server.input_recipes == {}


def test_in_use_low_registers_get_the_fieldbus_hint() -> None:
    link = Link()
    names = ["input_int_register_0", "input_double_register_23", "input_int_register_24"]
    link.to_server(link.client.setup_inputs(names))
    [event] = link.to_client(link.server.send(SetupInputsReply(0, (IN_USE, IN_USE, "INT32"))))
    with pytest.raises(FieldInUseError) as info:
        event.raise_for_failure()
    assert info.value.fields == ("input_int_register_0", "input_double_register_23")
    assert info.value.hint == REGISTER_HINT
    message = str(info.value)
    assert "input_int_register_0, input_double_register_23" in message
    assert "use 24-47" in message
    assert link.client.input_recipes == {} and link.server.input_recipes == {}


def test_in_use_high_register_has_no_hint() -> None:
    link = Link()
    link.to_server(link.client.setup_inputs(["input_int_register_30", "speed_slider_mask"]))
    [event] = link.to_client(link.server.send(SetupInputsReply(7, (IN_USE, "UINT32"))))
    assert event.recipe is None  # IN_USE wins over a non-zero id
    with pytest.raises(FieldInUseError) as info:
        event.raise_for_failure()
    assert info.value.fields == ("input_int_register_30",)
    assert info.value.hint is None
    assert link.client.input_recipes == {} and link.server.input_recipes == {}


def test_not_found_is_reported_before_in_use() -> None:
    link = Link()
    link.to_server(link.client.setup_inputs(["input_int_register_0", "input_int_register_30"]))
    [event] = link.to_client(link.server.send(SetupInputsReply(0, (IN_USE, NOT_FOUND))))
    with pytest.raises(FieldNotFoundError) as info:
        event.raise_for_failure()
    assert info.value.fields == ("input_int_register_30",)


def test_input_recipe_id_0_is_a_refusal() -> None:
    link = Link()
    link.to_server(link.client.setup_inputs(["input_int_register_30"]))
    [event] = link.to_client(link.server.send(SetupInputsReply(0, ("INT32",))))
    with pytest.raises(SetupError, match=r"refused input recipe input_int_register_30 \(id 0"):
        event.raise_for_failure()
    assert link.client.input_recipes == {} and link.server.input_recipes == {}


def test_text_messages_between_setup_replies() -> None:
    link = Link()
    client, server = link.client, link.server
    sent = client.setup_outputs(["timestamp"]) + client.setup_inputs(["input_int_register_24"])
    requests = link.to_server(sent)
    assert [type(r) for r in requests] == [SetupOutputs, SetupInputs]
    warning = TextMessage("SafetySetup has not been confirmed yet", "Controller", 2)
    stream = (
        server.send(warning)
        + link.answer(requests[0])
        + server.send(TextMessage("between", "", 3))
        + link.answer(requests[1])
    )
    events = link.to_client(stream)
    assert [type(e) for e in events] == [
        TextMessage,
        OutputsConfigured,
        TextMessage,
        InputsConfigured,
    ]
    assert events[0] == TextMessage("SafetySetup has not been confirmed yet", "", 2)
    assert events[1].recipe.names == ("timestamp",)
    assert events[3].recipe.names == ("input_int_register_24",)
    assert not client.awaiting_reply()


@pytest.mark.parametrize(
    "names",
    [
        b"input_int_register_24,input_double_register_24,",
        b"input_int_register_24,input_double_register_24\r\n",
        b"input_int_register_24, input_double_register_24,\r\n",
    ],
)
def test_server_tolerates_trailing_comma_and_crlf(names: bytes) -> None:
    server = ServerConnection()
    server.receive_data(frame(PackageType.CONTROL_PACKAGE_SETUP_INPUTS, names))
    server.receive_data(
        frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, b"timestamp,actual_q,\r\n")
    )
    assert drain(server) == [
        SetupInputs(("input_int_register_24", "input_double_register_24")),
        SetupOutputs(("timestamp", "actual_q"), None),
    ]
    server.send(SetupInputsReply(1, ("INT32", "DOUBLE")))
    assert server.input_recipes[1].names == ("input_int_register_24", "input_double_register_24")


def test_server_tolerates_trailing_comma_in_v2_outputs() -> None:
    link = Link()
    link.exchange(link.client.request_protocol_version(2))
    payload = struct.pack(">d", 500.0) + b"timestamp,actual_q,\r\n"
    link.server.receive_data(frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, payload))
    assert drain(link.server) == [SetupOutputs(("timestamp", "actual_q"), 500.0)]


# Client-side validation ------------------------------------------------------------------------


def test_unknown_field_is_refused_before_sending() -> None:
    client = ClientConnection()
    with pytest.raises(
        UnknownFieldError, match="'actual_qq' is not an RTDE output field: did you mean actual_q"
    ) as info:
        client.setup_outputs(["timestamp", "actual_qq"])
    assert "actual_q" in info.value.suggestions
    with pytest.raises(UnknownFieldError, match="did you mean input_int_register_24"):
        client.setup_inputs(["input_int_register24"])
    with pytest.raises(UnknownFieldError, match="'actual_q' is not an RTDE input field"):
        client.setup_inputs(["actual_q"])
    assert not client.awaiting_reply()


def test_field_not_available_once_the_version_is_known() -> None:
    link = Link()
    client = link.client
    client.setup_outputs(["ft_raw_wrench"])  # accepted while the version is unknown
    link.client = client = ClientConnection()
    link.exchange(client.get_controller_version(), version=ControllerVersion(5, 8, 0))
    with pytest.raises(
        FieldNotAvailableError,
        match=r"'ft_raw_wrench' was introduced in 5\.9\.0; the controller is 5\.8\.0",
    ) as info:
        client.setup_outputs(["timestamp", "ft_raw_wrench"])
    assert info.value.fields == ("ft_raw_wrench",)
    assert info.value.introduced == "5.9.0"
    with pytest.raises(
        FieldNotAvailableError, match=r"input_int_register_24.*introduced in 5\.3\.0"
    ):
        client_with_version(ControllerVersion(5, 2, 0)).setup_inputs(["input_int_register_24"])


def client_with_version(version: ControllerVersion) -> ClientConnection:
    link = Link()
    link.exchange(link.client.get_controller_version(), version=version)
    return link.client


def test_field_not_on_the_series() -> None:
    client = client_with_version(CB3)
    with pytest.raises(FieldNotAvailableError, match="not available on this controller series"):
        client.setup_outputs(["ft_raw_wrench"])


@pytest.mark.parametrize(
    ("version", "good", "bad"),
    [
        (CB3, [1, 1.5, 125, 125.0], [0, 0.5, 125.01, 126, 500]),
        (E_SERIES, [1, 125, 126, 499.9, 500], [0, 0.99, 500.01, 501, 1000]),
        (None, [1, 500], [0, 501]),
    ],
)
def test_frequency_range(
    version: ControllerVersion | None, good: list[float], bad: list[float]
) -> None:
    link = Link()
    link.exchange(link.client.request_protocol_version(2))
    client = link.client
    if version is not None:
        link.exchange(client.get_controller_version(), version=version)
    maximum = 125 if version == CB3 else 500
    for frequency in good:
        assert client.check_frequency(frequency) == float(frequency)
        [request] = link.to_server(client.setup_outputs(["timestamp"], frequency))
        assert request.frequency == float(frequency)
        link.to_client(link.answer(request))
    for frequency in [*bad, float("nan"), float("inf"), -1]:
        with pytest.raises(
            InvalidValueError, match=rf"frequency .* Hz is outside 1\.\.{maximum} Hz"
        ):
            client.setup_outputs(["timestamp"], frequency)
    for wrong in ["100", True, None]:
        with pytest.raises(InvalidValueError, match="frequency must be a number"):
            client.check_frequency(wrong)  # type: ignore[arg-type]
    assert not client.awaiting_reply()


def test_frequency_error_names_the_series() -> None:
    with pytest.raises(InvalidValueError, match=r"CB3 controller 3\.15\.8"):
        client_with_version(CB3).check_frequency(200)
    with pytest.raises(InvalidValueError, match=r"e-Series controller 5\.24\.0"):
        client_with_version(E_SERIES).check_frequency(600)
    with pytest.raises(InvalidValueError, match="version not yet known"):
        ClientConnection().check_frequency(600)


@pytest.mark.parametrize(("version", "expected"), [(None, 125.0), (CB3, 125.0), (E_SERIES, 500.0)])
def test_v2_default_frequency_is_the_controller_maximum(
    version: ControllerVersion | None, expected: float
) -> None:
    link = Link()
    link.exchange(link.client.request_protocol_version(2))
    if version is not None:
        link.exchange(link.client.get_controller_version(), version=version)
    [request] = link.to_server(link.client.setup_outputs(["timestamp"]))
    assert request.frequency == expected


def test_v1_sends_no_frequency_even_when_given() -> None:
    client = ClientConnection()
    data = client.setup_outputs(["timestamp"], 10)
    assert data == frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, b"timestamp")
    with pytest.raises(InvalidValueError):
        client.setup_outputs(["timestamp"], 0)  # still validated


def test_name_list_checks() -> None:
    client = ClientConnection()
    with pytest.raises(InvalidValueError, match="at least one field"):
        client.setup_outputs([])
    with pytest.raises(InvalidValueError, match="named twice"):
        client.setup_outputs(["timestamp", "actual_q", "timestamp"])
    with pytest.raises(InvalidValueError, match="at least one field"):
        client.setup_inputs(" , ")
    # a single string is a comma-separated list, not a sequence of one-letter names
    assert client.setup_outputs("timestamp,actual_q") == client.setup_outputs(
        ["timestamp", "actual_q"]
    )


def test_send_inputs_needs_a_recipe_of_this_connection() -> None:
    link = Link()
    _, inputs = set_up(link, 2)
    stranger = InputRecipe.from_fields(INPUT_RECIPES[0], recipe_id=1)
    with pytest.raises(
        LocalProtocolError, match=r"input recipe 1 \(.*\) was not set up on this connection"
    ):
        link.client.send_inputs(stranger, INPUT_VALUES[0])
    with pytest.raises(InvalidValueError, match="missing: input_double_register_24"):
        link.client.send_inputs(inputs[0], {"input_int_register_24": 1})


# Reply matching --------------------------------------------------------------------------------


def test_reply_without_request() -> None:
    client = ClientConnection()
    unasked: list[Reply] = [
        StartReply(True),
        PauseReply(True),
        ProtocolVersionReply(True),
        ControllerVersionReply(E_SERIES),
        SetupInputsReply(1, ("INT32",)),
        SetupOutputsReply(None, ("DOUBLE",)),
    ]
    for reply in unasked:
        client.receive_data(encode_reply(reply, 1))
        with pytest.raises(
            RemoteProtocolError, match="reply received, but no such request is outstanding"
        ):
            client.next_event()
    assert client.next_event() is NEED_DATA


def test_replies_are_matched_in_order_per_type() -> None:
    link = Link()
    client = link.client
    sent = (
        client.setup_inputs(["input_int_register_24"])
        + client.start()
        + client.setup_inputs(["input_int_register_25", "input_int_register_26"])
    )
    requests = link.to_server(sent)
    events = link.to_client(b"".join(link.answer(r) for r in requests))
    assert events[0].names == ("input_int_register_24",) and events[0].recipe_id == 1
    assert events[1] == Started(True)
    assert events[2].names == ("input_int_register_25", "input_int_register_26")
    assert events[2].recipe_id == 2


def test_malformed_reply_still_answers_its_request() -> None:
    link = Link()
    client = link.client
    link.exchange(client.request_protocol_version(2))
    client.setup_outputs(["actual_q"])
    client.receive_data(frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, b"\x01\xff"))
    with pytest.raises(RemoteProtocolError, match="not valid UTF-8"):
        client.next_event()
    assert not client.awaiting_reply()
    # the next reply belongs to the next request, not to the one whose reply was malformed
    [request] = link.to_server(client.setup_outputs(["timestamp"]))
    [event] = link.to_client(link.answer(request))
    assert event.recipe.names == ("timestamp",)


def test_wrong_number_of_types_in_a_reply() -> None:
    client = ClientConnection()
    client.setup_outputs(["timestamp", "actual_q"])
    client.receive_data(encode_reply(SetupOutputsReply(None, ("DOUBLE",)), 1))
    with pytest.raises(RemoteProtocolError, match="SETUP_OUTPUTS reply has 1 types for 2 names"):
        client.next_event()
    client.setup_inputs(["input_int_register_24"])
    client.receive_data(encode_reply(SetupInputsReply(0, ("INT32", IN_USE)), 1))
    with pytest.raises(RemoteProtocolError, match="SETUP_INPUTS reply has 2 types for 1 names"):
        client.next_event()
    assert client.output_recipe is None and client.input_recipes == {}
    assert not client.awaiting_reply()


def test_unknown_type_string_in_a_reply() -> None:
    client = ClientConnection()
    client.setup_outputs(["timestamp"])
    client.setup_inputs(["input_int_register_24"])
    client.receive_data(encode_reply(SetupOutputsReply(None, ("FLOAT64",)), 1))
    client.receive_data(encode_reply(SetupInputsReply(1, ("STRING",)), 1))
    with pytest.raises(
        RemoteProtocolError, match="SETUP_OUTPUTS reply: unknown RTDE type 'FLOAT64'"
    ):
        client.next_event()
    with pytest.raises(RemoteProtocolError, match="SETUP_INPUTS reply: unknown RTDE type 'STRING'"):
        client.next_event()


def test_server_cannot_answer_what_was_not_asked() -> None:
    server = ServerConnection()
    cases: list[tuple[Reply, str]] = [
        (ProtocolVersionReply(True), "REQUEST_PROTOCOL_VERSION"),
        (SetupOutputsReply(1, ("DOUBLE",)), "SETUP_OUTPUTS"),
        (SetupInputsReply(1, ("INT32",)), "SETUP_INPUTS"),
    ]
    for reply, what in cases:
        with pytest.raises(LocalProtocolError, match=f"no {what} request to answer"):
            server.send(reply)
    with pytest.raises(LocalProtocolError, match="no output recipe"):
        server.encode_outputs([1.0])


def test_server_start_and_pause_state() -> None:
    server = ServerConnection()
    server.send(StartReply(False))
    assert not server.streaming
    server.send(StartReply(True))
    assert server.streaming
    server.send(PauseReply(True))
    assert not server.streaming


# Fragmentation ---------------------------------------------------------------------------------


def pipelined_client() -> ClientConnection:
    client = ClientConnection()
    client.request_protocol_version(2)
    client.get_controller_version()
    client.setup_outputs(["timestamp", "actual_q", "robot_mode"])
    client.setup_inputs(["input_int_register_24", "input_bit_register_64"])
    client.start()
    client.pause()
    return client


def controller_stream() -> bytes:
    recipe = OutputRecipe(
        ["timestamp", "actual_q", "robot_mode"], ["DOUBLE", "VECTOR6D", "INT32"], 1
    )

    def data(step: int) -> bytes:
        return frame(
            PackageType.DATA_PACKAGE, recipe.encode([step / 500, *range(step, step + 6), step])
        )

    return b"".join(
        [
            encode_reply(ProtocolVersionReply(True), 1),
            encode_reply(TextMessage("SafetySetup has not been confirmed yet", "Controller", 2), 2),
            encode_reply(ControllerVersionReply(E_SERIES), 2),
            encode_reply(SetupOutputsReply(1, ("DOUBLE", "VECTOR6D", "INT32")), 2),
            encode_reply(SetupInputsReply(1, ("INT32", "BOOL")), 2),
            encode_reply(StartReply(True), 2),
            data(1),
            data(2),
            encode_reply(TextMessage("", "", 3), 2),
            data(3),
            encode_reply(PauseReply(True), 2),
        ]
    )


def reference_events() -> list[Any]:
    client = pipelined_client()
    client.receive_data(controller_stream())
    return [summary(e) for e in drain(client)]


def test_reference_stream_has_every_kind_of_event() -> None:
    events = reference_events()
    assert len(events) == 11
    kinds = [e[0] if isinstance(e, tuple) else type(e).__name__ for e in events]
    assert kinds == [
        "ProtocolVersionAccepted",
        "TextMessage",
        "ControllerVersionReply",
        "OutputsConfigured",
        "InputsConfigured",
        "StartReply",
        "data",
        "data",
        "TextMessage",
        "data",
        "PauseReply",
    ]


def test_client_every_split_point_gives_the_same_events() -> None:
    stream = controller_stream()
    expected = reference_events()
    for cut in range(len(stream) + 1):
        client = pipelined_client()
        client.receive_data(stream[:cut])
        events = drain(client)
        client.receive_data(stream[cut:])
        events += drain(client)
        assert [summary(e) for e in events] == expected, f"split at byte {cut}"


def test_client_byte_by_byte_gives_the_same_events() -> None:
    stream = controller_stream()
    client = pipelined_client()
    events = []
    for i in range(len(stream)):
        client.receive_data(stream[i : i + 1])
        events += drain(client)
        if i < len(stream) - 1:
            assert client.pending_bytes > 0 or client.next_event() is NEED_DATA
    assert [summary(e) for e in events] == reference_events()
    assert client.pending_bytes == 0


def server_stream_and_reference() -> tuple[Link, bytes, list[Any]]:
    link = Link()
    set_up(link, 2)
    client = link.client
    stream = b"".join(
        [
            client.get_controller_version(),
            client.setup_inputs(["standard_digital_output"]),
            client.send_message("from the client", "tests", 1),
            client.start(),
            *(
                client.send_inputs(r, v)
                for r, v in zip(client.input_recipes.values(), INPUT_VALUES, strict=True)
            ),
            client.setup_outputs(["timestamp", "actual_q"], 125),
            client.pause(),
        ]
    )
    return (
        link,
        stream,
        [
            GetControllerVersion(),
            SetupInputs(("standard_digital_output",)),
            TextMessage("from the client", "tests", 1),
            Start(),
            *(("inputs", i + 1, (i + 1, *values_flat(i))) for i in range(3)),
            SetupOutputs(("timestamp", "actual_q"), 125.0),
            Pause(),
        ],
    )


def values_flat(index: int) -> list[Any]:
    flat: list[Any] = []
    for value in INPUT_VALUES[index].values():
        flat.extend(value if isinstance(value, tuple) else [value])
    return flat


def fresh_server_like(link: Link) -> ServerConnection:
    server = ServerConnection()
    server.protocol_version = link.server.protocol_version
    server.input_recipes = dict(link.server.input_recipes)
    return server


def test_server_every_split_point_gives_the_same_events() -> None:
    link, stream, expected = server_stream_and_reference()
    for cut in range(0, len(stream) + 1):
        server = fresh_server_like(link)
        server.receive_data(stream[:cut])
        events = drain(server)
        server.receive_data(stream[cut:])
        events += drain(server)
        assert [summary(e) for e in events] == expected, f"split at byte {cut}"
    server = fresh_server_like(link)
    events = []
    for i in range(len(stream)):
        server.receive_data(stream[i : i + 1])
        events += drain(server)
    assert [summary(e) for e in events] == expected


# Malformed input -------------------------------------------------------------------------------

NEXT = TextMessage("next", "sim", 3)


def client_in_v2_with_outputs() -> ClientConnection:
    link = Link()
    set_up(link, 2)
    return link.client


def rejects_then_continues(
    conn: ClientConnection | ServerConnection, bad: bytes, match: str
) -> None:
    if isinstance(conn, ClientConnection):
        good = encode_reply(NEXT, conn.protocol_version)
        expected = NEXT if conn.protocol_version == 2 else TextMessage("next", "", 3)
    else:
        good, expected = encode_request(NEXT, conn.protocol_version), NEXT
    conn.receive_data(bad + good)
    with pytest.raises(RemoteProtocolError, match=match):
        conn.next_event()
    assert conn.next_event() == expected
    assert conn.next_event() is NEED_DATA


CLIENT_BAD_PACKAGES = [
    ("unknown type", None, frame(ord("X"), b"abc"), r"unknown RTDE package type 88 \('X'\)"),
    ("type 0", None, frame(0), "unknown RTDE package type 0"),
    (
        "V reply empty",
        "request_protocol_version",
        frame(ord("V")),
        "REQUEST_PROTOCOL_VERSION reply payload is 0 bytes, expected exactly 1",
    ),
    ("V reply long", "request_protocol_version", frame(ord("V"), b"\x01\x01"), "is 2 bytes"),
    (
        "v reply short",
        "get_controller_version",
        frame(ord("v"), bytes(12)),
        "GET_URCONTROL_VERSION reply payload is 12 bytes, expected exactly 16",
    ),
    ("v reply long", "get_controller_version", frame(ord("v"), bytes(20)), "is 20 bytes"),
    ("S reply empty", "start", frame(ord("S")), "START reply payload is 0 bytes"),
    ("S reply long", "start", frame(ord("S"), b"\x01\x00"), "START reply payload is 2 bytes"),
    ("P reply empty", "pause", frame(ord("P")), "PAUSE reply payload is 0 bytes"),
    ("P reply long", "pause", frame(ord("P"), b"\x01\x00"), "PAUSE reply payload is 2 bytes"),
    ("O reply empty", "outputs", frame(ord("O")), "SETUP_OUTPUTS reply is empty"),
    ("O reply bad UTF-8", "outputs", frame(ord("O"), b"\x01DOUBLE\xff"), "not valid UTF-8"),
    ("I reply empty", "inputs", frame(ord("I")), "SETUP_INPUTS reply is empty"),
    ("I reply bad UTF-8", "inputs", frame(ord("I"), b"\x01\xc3"), "not valid UTF-8"),
    ("text empty", None, frame(ord("M")), "TEXT_MESSAGE payload is empty"),
    ("text overrun", None, frame(ord("M"), b"\x09abc"), "message length 9 runs past"),
    ("text trailing", None, frame(ord("M"), b"\x00\x00\x03\x03"), "lengths .0, 0. need 3"),
    ("text bad UTF-8", None, frame(ord("M"), b"\x01\xff\x00\x03"), "not valid UTF-8"),
    ("reply without request", None, frame(ord("S"), b"\x01"), "no such request is outstanding"),
    (
        "data wrong recipe id",
        None,
        frame(ord("U"), b"\x02" + bytes(93)),
        "DATA_PACKAGE for recipe id 2, but the output recipe is 1",
    ),
    (
        "data short",
        None,
        b"\x00\x10\x55\x01" + bytes(12),
        "DATA_PACKAGE payload is 13 bytes, but output recipe 1",
    ),
    (
        "data long",
        None,
        frame(ord("U"), bytes(200)),
        "is 200 bytes, but output recipe 1 .6 fields. needs 94",
    ),
    ("data empty", None, frame(ord("U")), "DATA_PACKAGE payload is 0 bytes"),
]

REQUESTERS = {
    "request_protocol_version": lambda c: c.request_protocol_version(2),
    "get_controller_version": lambda c: c.get_controller_version(),
    "start": lambda c: c.start(),
    "pause": lambda c: c.pause(),
    "outputs": lambda c: c.setup_outputs(["timestamp"]),
    "inputs": lambda c: c.setup_inputs(["input_int_register_24"]),
}


@pytest.mark.parametrize(
    ("pending", "bad", "match"),
    [case[1:] for case in CLIENT_BAD_PACKAGES],
    ids=[case[0] for case in CLIENT_BAD_PACKAGES],
)
def test_client_rejects_bad_package_and_continues(
    pending: str | None, bad: bytes, match: str
) -> None:
    client = client_in_v2_with_outputs()
    if pending is not None:
        REQUESTERS[pending](client)
    rejects_then_continues(client, bad, match)
    assert not client.awaiting_reply()


def test_client_data_without_an_output_recipe() -> None:
    for version in (1, 2):
        client = ClientConnection()
        client.protocol_version = version
        rejects_then_continues(
            client,
            frame(ord("U"), b"\x01" + bytes(8)),
            "DATA_PACKAGE received but no output recipe is set up",
        )


def test_client_v1_text_and_data_errors() -> None:
    link = Link()
    set_up(link, 1)
    client = link.client
    rejects_then_continues(client, frame(ord("M")), "expected a level byte")
    rejects_then_continues(client, frame(ord("M"), b"\x03\xfe"), "not valid UTF-8")
    rejects_then_continues(
        client,
        frame(ord("U"), bytes(92)),
        "is 92 bytes, but output recipe None .6 fields. needs 93",
    )


SERVER_BAD_PACKAGES = [
    ("unknown type", frame(ord("Z"), b"?"), r"unknown RTDE package type 90 \('Z'\)"),
    (
        "V short",
        frame(ord("V"), b"\x02"),
        "REQUEST_PROTOCOL_VERSION payload is 1 bytes, expected exactly 2",
    ),
    ("V long", frame(ord("V"), b"\x00\x02\x00"), "is 3 bytes, expected exactly 2"),
    ("v with payload", frame(ord("v"), b"\x00"), "GET_URCONTROL_VERSION payload is 1 bytes"),
    ("S with payload", frame(ord("S"), b"\x00"), "START payload is 1 bytes, expected exactly 0"),
    ("P with payload", frame(ord("P"), b"\x00"), "PAUSE payload is 1 bytes, expected exactly 0"),
    ("O too short", frame(ord("O"), bytes(4)), "SETUP_OUTPUTS payload is 4 bytes, too short"),
    ("O bad UTF-8", frame(ord("O"), bytes(8) + b"\xff"), "SETUP_OUTPUTS: text is not valid UTF-8"),
    ("I bad UTF-8", frame(ord("I"), b"in\xffput"), "SETUP_INPUTS: text is not valid UTF-8"),
    ("text overrun", frame(ord("M"), b"\x05hi"), "message length 5 runs past"),
    ("text v1 controller layout", frame(ord("M"), b"\x03hello"), "lengths .3, 108. need 114"),
    ("data empty", frame(ord("U")), "DATA_PACKAGE payload is empty, expected a recipe id"),
    (
        "data unknown recipe",
        frame(ord("U"), b"\x09" + bytes(12)),
        "input DATA_PACKAGE for unknown recipe id 9",
    ),
    ("data recipe 0", frame(ord("U"), b"\x00"), "unknown recipe id 0"),
    (
        "data short",
        frame(ord("U"), b"\x01" + bytes(11)),
        "input DATA_PACKAGE is 12 bytes, but input recipe 1 needs 13",
    ),
    ("data long", frame(ord("U"), b"\x01" + bytes(13)), "is 14 bytes, but input recipe 1 needs 13"),
]


@pytest.mark.parametrize(
    ("bad", "match"),
    [case[1:] for case in SERVER_BAD_PACKAGES],
    ids=[case[0] for case in SERVER_BAD_PACKAGES],
)
def test_server_rejects_bad_package_and_continues(bad: bytes, match: str) -> None:
    link = Link()
    set_up(link, 2)
    rejects_then_continues(link.server, bad, match)


@pytest.mark.parametrize("size", [0, 1, 2])
def test_broken_header_keeps_raising(size: int) -> None:
    for conn in (ClientConnection(), ServerConnection()):
        conn.receive_data(struct.pack(">HB", size, ord("M")) + encode_reply(NEXT, 2))
        for _ in range(3):
            with pytest.raises(
                RemoteProtocolError, match=f"package size {size} is smaller than the 3-byte header"
            ):
                conn.next_event()
        with pytest.raises(RemoteProtocolError, match="out of sync"):
            conn.receive_data(encode_reply(NEXT, 2))


def test_broken_header_after_good_packages() -> None:
    client = ClientConnection()
    client.receive_data(encode_reply(NEXT, 1) + b"\x00\x00\x00")
    assert client.next_event() == TextMessage("next", "", 3)
    with pytest.raises(RemoteProtocolError, match="out of sync"):
        client.next_event()


def test_partial_header_is_not_an_error() -> None:
    client = ClientConnection()
    client.receive_data(b"\x00")
    assert client.next_event() is NEED_DATA
    client.receive_data(b"\x00")
    assert client.next_event() is NEED_DATA
    client.receive_data(b"M")
    with pytest.raises(RemoteProtocolError, match="package size 0"):
        client.next_event()


@pytest.mark.parametrize("make", [ClientConnection, ServerConnection])
def test_buffer_is_bounded(make: type[ClientConnection] | type[ServerConnection]) -> None:
    conn = make(max_buffer=64)
    good = encode_request(NEXT, 2) if make is ServerConnection else encode_reply(NEXT, 1)
    conn.receive_data(b"\x00\xff")  # the start of a 255-byte package that can never fit
    conn.receive_data(bytes(62))  # exactly at the bound
    with pytest.raises(
        RemoteProtocolError, match="more than 64 bytes received without being consumed"
    ):
        conn.receive_data(b"\x00")
    # bytes were dropped: the stream cannot be trusted any more
    with pytest.raises(RemoteProtocolError, match="more than 64 bytes"):
        conn.next_event()
    with pytest.raises(RemoteProtocolError, match="more than 64 bytes"):
        conn.receive_data(good)


def test_consumed_bytes_do_not_count_against_the_bound() -> None:
    client = ClientConnection(max_buffer=64)
    package = encode_reply(TextMessage("x" * 40, "", 3), 1)  # 44 bytes
    for _ in range(20):
        client.receive_data(package)
        assert client.next_event() == TextMessage("x" * 40, "", 3)
    client.receive_data(package[:30])
    with pytest.raises(RemoteProtocolError, match="more than 64 bytes"):
        client.receive_data(package)  # 30 pending + 44 > 64


def test_one_huge_read_is_refused() -> None:
    server = ServerConnection(max_buffer=1000)
    with pytest.raises(RemoteProtocolError, match="more than 1000 bytes"):
        server.receive_data(bytes(1001))


def test_no_output_data_reply_class_confusion() -> None:
    # OutputData is a reply; a server encodes it in its own protocol version
    server = ServerConnection()
    assert server.send(OutputData(None, b"\x01")) == frame(PackageType.DATA_PACKAGE, b"\x01")
