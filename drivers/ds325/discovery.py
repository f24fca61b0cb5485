"""Finding the DS325's two capture nodes by USB id through sysfs, never by a fixed ``/dev/videoN``.

Each V4L2 node is ``<sysfs>/class/video4linux/videoN``; its ``device`` link points at the USB
interface, whose parent directory is the USB device with ``idVendor`` and ``idProduct``. Of the
DS325's four nodes, the two with ``index`` 0 capture video (the others carry metadata); which of
them is colour and which depth is told later by the frame sizes they offer.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drivers.ds325 import USB_PRODUCT_ID, USB_VENDOR_ID


class DiscoveryError(LookupError):
    """No usable DS325; the message says what was found instead."""


@dataclass(frozen=True)
class Ds325Nodes:
    """One plugged-in DS325: its USB device's sysfs name (``1-1.2``) and its capture nodes."""

    usb_path: str
    devices: tuple[str, ...]
    """``/dev/videoN`` of each capture node, in node-number order."""


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return ""


def _node_number(name: str) -> int:
    digits = name.removeprefix("video")
    return int(digits) if digits.isdigit() else 1 << 30


def find_ds325(sysfs_root: Path, usb_path: str = "") -> Ds325Nodes:
    """The DS325 under ``sysfs_root`` (the one at ``usb_path`` when given); raise :class:`DiscoveryError`."""
    usb_id = f"{USB_VENDOR_ID:04x}:{USB_PRODUCT_ID:04x}"
    class_dir = sysfs_root / "class" / "video4linux"
    if not class_dir.is_dir():
        raise DiscoveryError(f"no DS325 (USB {usb_id}): no V4L2 device at all ({class_dir} is missing)")
    found: dict[str, list[str]] = {}
    for node in sorted(class_dir.iterdir(), key=lambda p: _node_number(p.name)):
        interface = (node / "device").resolve()
        usb_device = interface.parent
        vendor, product = _read(usb_device / "idVendor"), _read(usb_device / "idProduct")
        if (vendor.lower(), product.lower()) != (f"{USB_VENDOR_ID:04x}", f"{USB_PRODUCT_ID:04x}"):
            continue
        if _read(node / "index") not in ("", "0"):
            continue  # a metadata node
        found.setdefault(usb_device.name, []).append(f"/dev/{node.name}")
    if not found:
        raise DiscoveryError(f"no DS325 (USB {usb_id}) is plugged in (looked under {class_dir})")
    if usb_path:
        if usb_path not in found:
            raise DiscoveryError(f"no DS325 at USB path {usb_path!r} (found at: {', '.join(sorted(found))})")
        chosen = usb_path
    elif len(found) > 1:
        raise DiscoveryError(f"{len(found)} DS325 are plugged in ({', '.join(sorted(found))}): set usb_path")
    else:
        chosen = next(iter(found))
    devices = found[chosen]
    if len(devices) < 2:
        raise DiscoveryError(
            f"the DS325 at USB {chosen} shows {len(devices)} capture node(s), expected colour and depth"
        )
    return Ds325Nodes(chosen, tuple(devices))
