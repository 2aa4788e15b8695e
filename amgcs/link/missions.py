"""The mission protocol over a link: :mod:`amgcs.link.mission_transfer`'s state machines
driven by the link's pump and clock; a plan's mission, fence and rally points up and down."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

from amgcs.link import mission_transfer as mt
from amgcs.link.errors import MissionRejected, MissionTimeout
from amsim.geofence import fence_from_items
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem
from amsim.mission_files.model import MissionPlan

__all__ = ["MissionsMixin"]


class MissionsMixin:
    """The mission transfers of :class:`amgcs.link.Client` (over the methods of
    :class:`~amgcs.link.connection.Link`)."""

    def _encode(self, out: mt.Outgoing) -> Any:
        ts, tc = self.target_system, self.target_component
        if isinstance(out, mt.SendCount):
            return mavlink.MAVLink_mission_count_message(ts, tc, out.count, out.mission_type)
        if isinstance(out, mt.SendItem):
            it = out.item
            return mavlink.MAVLink_mission_item_int_message(
                ts, tc, out.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, out.mission_type)
        if isinstance(out, mt.SendRequestList):
            return mavlink.MAVLink_mission_request_list_message(ts, tc, out.mission_type)
        if isinstance(out, mt.SendRequest):
            return mavlink.MAVLink_mission_request_int_message(ts, tc, out.seq, out.mission_type)
        if isinstance(out, mt.SendAck):
            return mavlink.MAVLink_mission_ack_message(ts, tc, out.result, out.mission_type)
        if isinstance(out, mt.SendClearAll):
            return mavlink.MAVLink_mission_clear_all_message(ts, tc, out.mission_type)
        raise TypeError(f"not a mission message: {out!r}")

    def run_transfer(self, machine: Any, progress: Callable[[int, int], None] | None = None) -> Any:
        """Drive a :mod:`amgcs.link.mission_transfer` machine to its end over the link.

        Returns
        -------
        The machine (finished successfully).

        Raises
        ------
        MissionRejected, MissionTimeout
        """
        for out in machine.start(self.now()):
            self.send(self._encode(out))

        def on_message(msg: Any) -> bool:
            if self.from_vehicle(msg):
                for out in machine.handle(msg, self.now()):
                    self.send(self._encode(out))
            return machine.done

        while not machine.done:
            wait = max(0.0, min(machine.deadline() - self.now(), 0.25))
            self.pump(wait, on_message)
            for out in machine.tick(self.now()):
                self.send(self._encode(out))
            if progress is not None:
                total = machine.count if machine.count is not None else 0
                progress(machine.requested, total)
        if not machine.ok:
            failure = machine.failure
            kind = mt.MISSION_TYPES.get(machine.mission_type, str(machine.mission_type))
            verb = {"Upload": "upload", "Download": "download", "Clear": "clear"}[type(machine).__name__]
            what = f"{kind} {verb}"
            if failure.kind == "timeout":
                raise MissionTimeout(f"{what}: {failure.reason}{self.signing_hint()}")
            raise MissionRejected(what, failure.item, failure.result, failure.reason)
        return machine

    def upload_mission(self, plan: MissionPlan, progress: Callable[[int, int], None] | None = None) -> None:
        """Upload the plan's mission, and its fence and rally points when it has some."""
        self._upload(plan.items, mavlink.MAV_MISSION_TYPE_MISSION, progress)
        fence = plan.fence_mission_items()
        if fence:
            self._upload(fence, mavlink.MAV_MISSION_TYPE_FENCE)
        rally = plan.rally_mission_items()
        if rally:
            self._upload(rally, mavlink.MAV_MISSION_TYPE_RALLY)

    def _timing(self) -> dict[str, Any]:
        """Keyword arguments of a :mod:`amgcs.link.mission_transfer` machine: the re-send timing."""
        out: dict[str, Any] = {}
        if self.retry_s is not None:
            out["timeout_s"] = float(self.retry_s)
        if self.retries is not None:
            out["max_retries"] = int(self.retries)
        return out

    def _upload(self, items: Sequence[MissionItem], mission_type: int,
                progress: Callable[[int, int], None] | None = None, attempts: int = 3) -> None:
        """One list; an upload the vehicle cancelled (it lost our items) is started again."""
        for attempt in range(attempts):
            try:
                self.run_transfer(mt.Upload(items, mission_type, **self._timing()), progress)
                return
            except MissionRejected as exc:
                if exc.result != mavlink.MAV_MISSION_OPERATION_CANCELLED or attempt == attempts - 1:
                    raise
                self.on_note(f"the vehicle cancelled the upload (items lost); trying again ({attempt + 2} "
                             f"of {attempts})")

    def download_items(self, mission_type: int = 0,
                       progress: Callable[[int, int], None] | None = None) -> list[MissionItem]:
        """Download one list."""
        return list(self.run_transfer(mt.Download(mission_type, **self._timing()), progress).items)

    def download_mission(self, progress: Callable[[int, int], None] | None = None) -> MissionPlan:
        """Download mission, fence and rally points (fence/rally skipped if refused)."""
        items = self.download_items(mavlink.MAV_MISSION_TYPE_MISSION, progress)
        fence: tuple = ()
        rally: list[MissionItem] = []
        try:
            fence_items = self.download_items(mavlink.MAV_MISSION_TYPE_FENCE)
            fence = fence_from_items(fence_items)
            rally = self.download_items(mavlink.MAV_MISSION_TYPE_RALLY)
        except (MissionRejected, ValueError):
            pass
        home = self.state.home
        rally_points = tuple(dataclasses.replace(r, current=0) for r in rally)
        return MissionPlan(items=tuple(items), fence=fence, rally=rally_points,
                           planned_home=home)

    def clear_mission(self, mission_type: int = mavlink.MAV_MISSION_TYPE_ALL) -> None:
        """MISSION_CLEAR_ALL (default: mission, fence and rally)."""
        self.run_transfer(mt.Clear(mission_type, **self._timing()))
