"""C names, frames and descriptions of the flight software's Signals (for the header and the README).

Nothing here is a hand-kept index map: a struct member is a :class:`~adcs_opt.models.plant.Signal`,
its C name the signal name with dots as underscores, its unit the Signal's, and its frame read from
the frame letters the project puts in names (CONVENTIONS, "Frames in names": ``q_BI``,
``omega_BI_B``, ``r_I``, ``B_B``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from adcs_opt.codegen.csource import CodegenError
from adcs_opt.models.plant import Signal

FRAMES = {
    "B": "body frame B",
    "I": "inertial frame I (GCRS)",
    "O": "orbit frame O (LVLH: o3 nadir, o2 = -orbit normal)",
    "E": "Earth-fixed frame E",
    "R": "target frame R",
}

_C_KEYWORDS = {"int", "float", "double", "char", "void", "if", "else", "for", "while", "return", "struct", "const"}


def c_identifier(name: str) -> str:
    """``"est.innovation.fss.sun_B"`` -> ``"est_innovation_fss_sun_B"`` (a valid C identifier)."""
    out = re.sub(r"\W", "_", name)
    if not out or out[0].isdigit() or out in _C_KEYWORDS:
        out = "s_" + out
    return out


def frame_note(name: str) -> str:
    """The frames a signal name states, read from its last dotted part after the quantity's name.

    ``q_BI``: attitude of B relative to I; ``omega_BI_B``: rate of B relative to I, components in B;
    ``B_I`` / ``held_B_I`` / ``r_I_obc``: components in I (the last single frame letter); ``B_prev``: none.
    """
    tokens = name.split(".")[-1].split("_")
    quantity, rest = tokens[0], tokens[1:]
    notes = []
    for tok in rest:
        if len(tok) == 2 and tok[0] in FRAMES and tok[1] in FRAMES and tok[0] != tok[1]:
            if quantity == "q":
                notes.append(
                    f"attitude of {tok[0]} relative to {tok[1]}, scalar last; A(q) maps {tok[1]} components to "
                    f"{tok[0]} components"
                )
            else:
                notes.append(f"{'rate' if quantity == 'omega' else 'motion'} of {tok[0]} relative to {tok[1]}")
    singles = [tok for tok in rest if tok in FRAMES]
    if singles:
        notes.append(f"components in the {FRAMES[singles[-1]]}")
    return "; ".join(notes)


def component_labels(sig: Signal) -> tuple[str, ...]:
    """Labels of the components, as in the table columns (``x, y, z`` for a 3-vector)."""
    if sig.labels:
        return tuple(sig.labels)
    return ("x", "y", "z") if sig.size == 3 else tuple(str(i) for i in range(sig.size))


@dataclass(frozen=True)
class Member:
    """One struct member: the Signal, its C name and its offset in the flat vector."""

    signal: Signal
    c_name: str
    offset: int

    @property
    def declaration(self) -> str:
        return f"adcs_real {self.c_name}" + ("" if self.signal.size == 1 else f"[{self.signal.size}]")

    def comment(self) -> str:
        s = self.signal
        parts = [f"{s.name} [{s.unit}]"]
        frame = frame_note(s.name)
        if frame:
            parts.append(frame)
        if s.size > 1:
            parts.append("components " + ", ".join(component_labels(s)))
        return "; ".join(parts)


def members(signals, *, group: str) -> tuple[Member, ...]:
    """Struct members of ``signals`` in order; two signals with one C name raise :class:`CodegenError`."""
    out, seen, offset = [], {}, 0
    for s in signals:
        c = c_identifier(s.name)
        if c in seen:
            raise CodegenError(f"{group}: signals {seen[c]!r} and {s.name!r} have the same C name {c!r}")
        seen[c] = s.name
        out.append(Member(s, c, offset))
        offset += s.size
    return tuple(out)
