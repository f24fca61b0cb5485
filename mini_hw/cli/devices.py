"""``mini devices``: which driver fills each device slot, and whether it opens and answers."""

from __future__ import annotations

import argparse
from typing import Any

from mini_hw.clock import MonotonicClock
from mini_hw.config import load_config
from mini_hw.errors import HalError
from mini_hw.resources import build_device, build_resources


def register(sub: Any) -> None:
    p = sub.add_parser("devices", help="list each device, its driver, and whether it opens and answers")
    p.add_argument("--config", metavar="FILE", help="robot config (TOML); default: every device is a fake")
    p.add_argument("--no-open", action="store_true", help="only show the configured drivers, do not open them")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config)
    clock = MonotonicClock()
    failures = 0
    print(f"config: {cfg.source}")
    resources = build_resources(cfg, clock)
    broken: dict[str, str] = {}
    for name, resource in resources.items():
        try:
            if not args.no_open:
                resource.open()
        except HalError as exc:
            broken[name] = exc.message
    for kind, dev_cfg in cfg.devices.items():
        status = "not opened"
        if dev_cfg.resource in broken:
            status = f"failed: resource {dev_cfg.resource!r} did not open: {broken[dev_cfg.resource]}"
            failures += 1
        elif not args.no_open:
            device = build_device(dev_cfg, clock, resources)
            try:
                device.open()
                health = device.health()
                status = (
                    (f"ok ({health.detail})" if health.detail else "ok") if health.ok else f"unhealthy: {health.detail}"
                )
                failures += 0 if health.ok else 1
            except HalError as exc:
                status = f"failed: {exc.message}"
                failures += 1
            finally:
                try:
                    device.close()
                except HalError as exc:
                    status += f" (close failed: {exc.message})"
        print(f"{kind:8} {dev_cfg.driver:12} {dev_cfg.driver_class.__name__:24} {status}")
    for resource in resources.values():
        resource.close()
    return 1 if failures else 0
