"""Mini's five joints on a Dynamixel bus: the :class:`~mini_hw.devices.servos.Servos` driver.

Each joint is one servo id. Joint angles (degrees, 0 at the joint's centre) map to raw positions
through the joint's ``offsets_deg`` and ``directions`` and the model's control table. The HAL
checks every target against the joint limits before :meth:`DynamixelServos._move` runs, and the
driver checks at configuration time that those limits map to valid raw positions, so no
out-of-range position is ever sent.

A move is one broadcast SYNC_WRITE (profile velocity and goal position together when they are
adjacent in the table, as on the X series); positions are one SYNC_READ (Protocol 2.0) or one READ
per servo (1.0). A servo that stops answering makes the call fail after the bounded retries with
:class:`~drivers.dynamixel.errors.DynamixelTimeoutError` naming the joint, marks the device
unhealthy and queues a :class:`~mini_hw.events.FaultEvent`; a pulled cable does the same with
:class:`~mini_hw.errors.DeviceDisconnectedError`, and later calls reconnect (at most once per
``reconnect_interval_s``) and restore torque.
"""

from __future__ import annotations

from typing import Any

from drivers.dynamixel.bus import BusStats, DynamixelBus
from drivers.dynamixel.codec import CODECS, Codec
from drivers.dynamixel.control_table import CONTROL_TABLES, ControlTable
from drivers.dynamixel.errors import (
    DynamixelHardwareError,
    DynamixelProtocolError,
    DynamixelStatusError,
    DynamixelTimeoutError,
)
from drivers.dynamixel.identify import identify
from drivers.dynamixel.items import ControlTableAccess
from drivers.dynamixel.params import DEFAULT_IDS, DynamixelParams, joint_to_ticks
from drivers.dynamixel.safety import ServoGuard
from drivers.link_faults import LinkFaults
from mini_hw.clock import Clock
from mini_hw.device import DeviceHealth
from mini_hw.devices.servos import JointCommand, Servos
from mini_hw.errors import (
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceOperationError,
    HalError,
    InvalidCommandError,
)


class DynamixelServos(ControlTableAccess, Servos):
    """The robot's joints on one Dynamixel bus (X series in Protocol 2.0 by default)."""

    Params = DynamixelParams
    params: DynamixelParams

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self.table: ControlTable = CONTROL_TABLES[self.params.model]
        self.codec: Codec = CODECS[self.table.protocol]
        self._ids: dict[str, int] = dict(self.params.ids)
        self._joint_of: dict[int, str] = {v: k for k, v in self._ids.items()}
        self._bus: DynamixelBus | None = None
        self._link = LinkFaults(
            self.name, self.clock, self._report_fault, reconnect_interval_s=self.params.reconnect_interval_s
        )
        self._alerts: dict[int, int] = {}
        self._last_speed: dict[str, int] = {}
        self._torque: dict[str, bool] = {}
        self.models: dict[str, int] = {}
        """Model number of each joint's servo, read at open."""
        self.guard = ServoGuard(self, self.params.safety)

    # -- naming ----------------------------------------------------------------------------------
    def describe_id(self, dxl_id: int) -> str:
        joint = self._joint_of.get(dxl_id)
        return f"joint {joint!r} (id {dxl_id})" if joint else f"id {dxl_id}"

    def servo_id(self, joint: str) -> int:
        return self._ids[joint]

    def to_ticks(self, joint: str, deg: float) -> int:
        """Joint angle to raw position, through the joint's offset and direction."""
        p = self.params
        return joint_to_ticks(self.table, p.offsets_deg.get(joint, 0.0), p.directions.get(joint, 1), deg)

    def to_degrees(self, joint: str, ticks: int) -> float:
        p = self.params
        return p.directions.get(joint, 1) * (self.table.ticks_to_degrees(ticks) - p.offsets_deg.get(joint, 0.0))

    @property
    def bus(self) -> DynamixelBus:
        if self._bus is None:
            raise DeviceDisconnectedError(self.name, "not connected")
        return self._bus

    @property
    def stats(self) -> BusStats:
        """Bytes, transactions, retries and timeouts since the port was (re)opened."""
        return self.bus.stats

    # -- lifecycle -------------------------------------------------------------------------------
    def _make_bus(self) -> DynamixelBus:
        p = self.params
        return DynamixelBus(
            self.name,
            p.port,
            p.baudrate,
            self.codec,
            timeout_s=p.timeout_s,
            retries=p.retries,
            describe=self.describe_id,
            on_alert=self._on_alert,
        )

    def _open(self) -> None:
        bus = self._make_bus()
        bus.open()
        self._bus = bus
        try:
            self.models = identify(self.bus, self._ids, self.table, self.params, self.name)
            self._torque = {}
            if self.params.return_delay_us is not None:
                self._program_return_delay(self.params.return_delay_us)
            self._hold_and_enable(list(self._ids))
        except HalError as exc:
            bus.close()
            self._bus = None
            if isinstance(exc, DeviceInitError):
                raise
            raise DeviceInitError(
                self.name, f"servos on {self.params.port!r} did not initialise: {exc.message}"
            ) from exc
        self._link.problem = None
        self._alerts = {}

    def _program_return_delay(self, microseconds: int) -> None:
        """Write Return Delay Time (2 us units) where it differs; it is EEPROM, so torque goes off first."""
        if "return_delay_time" not in self.table.items:
            return
        item = self.table.item("return_delay_time")
        wanted = microseconds // 2
        current = self._read_all("return_delay_time", list(self._ids))
        stale = [j for j, value in current.items() if value != wanted]
        if stale:
            self._write_torque(stale, False)
            for joint in stale:
                self.bus.write(self._ids[joint], item.address, item.encode(wanted))

    def _close(self) -> None:
        bus = self._bus
        self._bus = None
        if bus is None:
            return
        try:
            if bus.is_open:
                # One broadcast reaches every servo at once; reading the flags back confirms it
                # (and tells which servo, if any, kept its torque).
                item = self.table.item("torque_enable")
                ids = list(self._ids.values())
                bus.sync_write(item.address, item.size, dict.fromkeys(ids, item.encode(0)))
                bus.sync_read(item.address, item.size, ids)
        except HalError:
            pass  # the transport is gone: nothing more can be done
        finally:
            bus.close()

    # -- faults and health -----------------------------------------------------------------------
    def _on_alert(self, dxl_id: int, error: int) -> None:
        if dxl_id in self._alerts:
            return
        self._alerts[dxl_id] = error
        detail = self.codec.alert_text(error) or "hardware alert"
        err = DynamixelHardwareError(self.name, f"{self.describe_id(dxl_id)}: {detail}", dxl_id, error)
        self._fault(err, new_problem=True)

    def _fault(self, err: HalError, *, new_problem: bool = False) -> None:
        """One fault event when the bus starts failing; ``new_problem`` (a new hardware alert)
        reports even if it was already failing."""
        self._link.fault(err, again=new_problem)

    def _recovered(self) -> None:
        if not self._alerts:
            self._link.recovered()

    def _call(self, fn: Any, *args: Any) -> Any:
        """Run one bus operation: reconnect if needed, turn failures into faults, note recoveries."""
        self._ensure_connected()
        try:
            result = fn(*args)
        except (DeviceDisconnectedError, DynamixelTimeoutError, DynamixelProtocolError) as exc:
            self._fault(exc)
            if isinstance(exc, DeviceDisconnectedError):
                self._drop_bus()
            raise
        self._recovered()
        return result

    def _drop_bus(self) -> None:
        if self._bus is not None:
            self._bus.close()
        self._link.note_attempt()

    def _ensure_connected(self) -> None:
        if self._bus is not None and self._bus.is_open:
            return
        self._link.require_attempt_due(f"bus {self.params.port!r} is disconnected")
        self.reconnect()

    def reconnect(self) -> None:
        """Reopen the port now, check every servo answers and restore the torque state."""
        self._require_open()
        self._link.note_attempt()
        if self._bus is not None:
            self._bus.close()
        bus = self._make_bus()
        try:
            bus.open()
        except DeviceInitError as exc:
            err = DeviceDisconnectedError(self.name, f"reconnection failed: {exc.message}")
            self._fault(err)
            raise err from exc
        self._bus = bus
        try:
            self.models = identify(self.bus, self._ids, self.table, self.params, self.name)
            torque_on = [j for j, on in self._torque.items() if on]
            self._alerts = {}
            if torque_on:
                self._hold_and_enable(torque_on)
        except HalError as exc:
            bus.close()
            err = DeviceDisconnectedError(self.name, f"reconnected to {self.params.port!r} but: {exc.message}")
            self._fault(err)
            raise err from exc
        self._recovered()

    def health(self) -> DeviceHealth:
        """PING every servo now (and decode hardware errors); never raises."""
        if not self.is_open:
            return DeviceHealth(False, "closed")
        try:
            self._ensure_connected()
        except HalError as exc:
            return DeviceHealth(False, exc.message)
        problems = []
        bus = self.bus
        for joint, dxl_id in self._ids.items():
            try:
                status = bus.ping(dxl_id)
            except DeviceDisconnectedError as exc:
                self._fault(exc)
                self._drop_bus()
                return DeviceHealth(False, exc.message)
            except HalError as exc:
                problems.append(exc.message)
                continue
            if self.codec.hardware_alert(status.error):
                problems.append(f"joint {joint!r} (id {dxl_id}): {self._hardware_text(dxl_id, status.error)}")
            else:
                self._alerts.pop(dxl_id, None)
        self.guard.check()  # temperature and error bits: rests or releases joints
        if problems:
            detail = "; ".join(problems)
            self._fault(DeviceOperationError(self.name, detail))
            return DeviceHealth(False, detail)
        self._recovered()
        if self.guard.resting:
            rests = "; ".join(f"joint {j!r} rests ({why})" for j, why in self.guard.resting.items())
            return DeviceHealth(False, rests)
        models = sorted({self.table.model_name(m) or f"model {m}" for m in self.models.values()})
        return DeviceHealth(True, f"{len(self._ids)} servos answer on {self.params.port} ({', '.join(models)})")

    def _hardware_text(self, dxl_id: int, error: int) -> str:
        text = self.codec.alert_text(error)
        if text is not None:
            return text
        name = self.table.hardware_error_item
        if name is None:
            return "hardware alert"
        item = self.table.item(name)
        try:
            bits = item.decode(self.bus.read(dxl_id, item.address, item.size))
        except HalError:
            return "hardware alert (hardware error status unreadable)"
        texts = [text for bit, text in self.table.hardware_error_bits.items() if bits & bit]
        return f"hardware alert: {', '.join(texts) or f'bits 0x{bits:02X}'} (reboot the servo to clear)"

    def hardware_errors(self) -> dict[str, str]:
        """Joints whose servo raises its hardware alert now, with the decoded reason."""
        self._require_open()
        out = {}
        for joint, dxl_id in self._ids.items():
            status = self._call(self.bus.ping, dxl_id)
            if self.codec.hardware_alert(status.error):
                out[joint] = self._hardware_text(dxl_id, status.error)
        return out

    # -- HAL hooks -------------------------------------------------------------------------------
    def _move(self, plan: dict[str, JointCommand]) -> None:
        plan = {j: c for j, c in plan.items() if j not in self.guard.resting}  # resting joints sit out
        if plan:
            self._call(self._send_move, plan)

    def _send_move(self, plan: dict[str, JointCommand]) -> None:
        table = self.table
        goal = table.item("goal_position")
        speed = table.item(table.speed_item)
        goals = {self._ids[j]: goal.encode(self.to_ticks(j, c.target_deg)) for j, c in plan.items()}
        raw_speeds = {j: table.speed_to_raw(c.speed_dps) for j, c in plan.items()}
        speeds = {self._ids[j]: speed.encode(raw) for j, raw in raw_speeds.items()}
        changed = any(self._last_speed.get(j) != raw for j, raw in raw_speeds.items())
        bus = self.bus
        if changed and speed.address + speed.size == goal.address:
            bus.sync_write(speed.address, speed.size + goal.size, {i: speeds[i] + goals[i] for i in goals})
        elif changed and goal.address + goal.size == speed.address:
            bus.sync_write(goal.address, speed.size + goal.size, {i: goals[i] + speeds[i] for i in goals})
        else:
            if changed:
                bus.sync_write(speed.address, speed.size, speeds)
            bus.sync_write(goal.address, goal.size, goals)
        self._last_speed.update(raw_speeds)

    def _read_all(self, item_name: str, joints: list[str]) -> dict[str, int]:
        item = self.table.item(item_name)
        data = self.bus.sync_read(item.address, item.size, [self._ids[j] for j in joints])
        return {j: item.decode(data[self._ids[j]]) for j in joints}

    def _positions(self) -> dict[str, float]:
        raw = self._call(self._read_all, "present_position", list(self._ids))
        return {j: self.to_degrees(j, ticks) for j, ticks in raw.items()}

    def _is_moving(self, joint: str | None) -> bool:
        joints = list(self._ids) if joint is None else [joint]
        flags = self._call(self._read_all, "moving", joints)
        return any(flags.values())

    def _set_torque(self, enabled: bool, joints: list[str]) -> None:
        if enabled:
            joints = [j for j in joints if j not in self.guard.resting]  # a resting joint stays off
            if joints:
                self._call(self._hold_and_enable, joints)
        else:
            self._call(self._write_torque, joints, False)

    def _hold_and_enable(self, joints: list[str]) -> None:
        """Set each goal to the present position, then torque on, so no joint jumps."""
        present = self._read_all("present_position", joints)
        goal = self.table.item("goal_position")
        self.bus.sync_write(goal.address, goal.size, {self._ids[j]: goal.encode(t) for j, t in present.items()})
        self._write_torque(joints, True)

    def _write_torque(self, joints: list[str], enabled: bool) -> None:
        item = self.table.item("torque_enable")
        for joint in joints:
            self.bus.write(self._ids[joint], item.address, item.encode(int(enabled)))
            self._torque[joint] = enabled

    # -- servo safety (drivers/dynamixel/safety.py) ----------------------------------------------
    def read_joints(self, item: str, joints: list[str]) -> dict[str, int]:
        """One control-table item of several joints' servos, in one SYNC_READ where the protocol has it."""
        self._require_open()
        result: dict[str, int] = self._call(self._read_all, item, joints)
        return result

    def rest_joint(self, joint: str, error: HalError) -> None:
        """Torque a joint off for safety and report it; it keeps its wish for torque for later."""
        wanted = self._torque.get(joint, False)
        try:
            self._call(self._write_torque, [joint], False)
        finally:
            self._torque[joint] = wanted
            self._report_fault(error)

    def release_joint(self, joint: str) -> None:
        """A rested joint is safe again: report it and give it its torque back if it had it."""
        if self._torque.get(joint):
            self._call(self._hold_and_enable, [joint])
        self._report_fault(None, recovered=True)

    def reboot_servo(self, joint: str) -> None:
        """Reboot a rested joint's servo to clear its error bits (torque stays off)."""
        wanted = self._torque.get(joint, False)
        self._torque[joint] = False
        try:
            self.reboot(joint)
        finally:
            self._torque[joint] = wanted

    def reboot(self, joint: str) -> None:
        """Reboot a joint's servo (clears a hardware error); its torque is restored afterwards."""
        self._require_open()
        if joint not in self._ids:
            raise InvalidCommandError(self.name, f"unknown joint {joint!r}")
        if not self.codec.supports_reboot:
            raise InvalidCommandError(self.name, "REBOOT needs Protocol 2.0")
        self._call(self.bus.reboot, self._ids[joint])
        self._alerts.pop(self._ids[joint], None)
        self.guard.recheck()
        if self._torque.get(joint):
            self._call(self._hold_and_enable, [joint])


__all__ = [
    "DEFAULT_IDS",
    "DynamixelParams",
    "DynamixelServos",
    "DynamixelStatusError",
    "DynamixelTimeoutError",
]
