"""``heightnorm devices``: list the OpenCL devices, marking the default one."""

from __future__ import annotations


def add_parser(subparsers) -> None:
    subparsers.add_parser("devices", help="list OpenCL devices",
                          description="List the OpenCL devices; '*' marks the one used by "
                                      "default.")


def run(args) -> int:
    from ..cl.runtime import list_devices, resolve_device
    default = resolve_device(None)
    for info in list_devices():
        mark = "*" if info.name == default.name.strip() and \
            info.platform == default.platform.name.strip() else " "
        print(f"{mark} {info}")
    return 0

