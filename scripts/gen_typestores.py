"""Writes the message definitions taxel ships for bags that carry none (rosbag2 sqlite3 bags
recorded before ROS 2 Iron have no message_definitions table): the standard interface packages
of ROS 1 Noetic and ROS 2 Humble, as the type stores of rosbags (the version pinned in
requirements-python.txt) hold them. Run: .venv/bin/python scripts/gen_typestores.py
"""

from pathlib import Path

from importlib.metadata import version
from rosbags.typesys import Stores, get_typestore

OUT = Path(__file__).resolve().parent.parent / "ingest" / "typestores"
SEPARATOR = "=" * 80


def write(store: Stores, ros_version: int, name: str, extra: tuple[Stores, str] | None = None) -> None:
    typestore = get_typestore(store)
    types = [(typestore, t) for t in sorted(typestore.fielddefs)]
    if extra:
        # Service events (ROS 2 Iron and later) need service_msgs, which Humble predates.
        later = get_typestore(extra[0])
        types += [(later, t) for t in sorted(later.fielddefs) if t.startswith(extra[1] + "/")]
    sections = []
    for source, typename in types:
        text, _ = source.gendefhash(typename, {}, ros_version)
        sections.append(f"MSG: {typename}\n{text.rstrip()}\n")
    header = (
        f"# Standard message definitions of {name}, one section per type, written by\n"
        f"# scripts/gen_typestores.py from the type store {store.value!r} of rosbags {version('rosbags')}\n"
        f"# (https://gitlab.com/ternaris/rosbags, Apache-2.0), which holds the definitions of the ROS\n"
        f"# interface packages (BSD-3-Clause / Apache-2.0). {len(sections)} types"
        + (f"; {extra[1]} from {extra[0].value!r}" if extra else "")
        + ".\n"
    )
    (OUT / f"{store.value}.msgs").write_text(header + "".join(f"{SEPARATOR}\n{s}" for s in sections))


OUT.mkdir(parents=True, exist_ok=True)
write(Stores.ROS1_NOETIC, 1, "ROS 1 Noetic")
write(Stores.ROS2_HUMBLE, 2, "ROS 2 Humble", (Stores.ROS2_JAZZY, "service_msgs"))
