"""One declaration per option: type, default, unit, range or choices, label, help, CLI flag.

The options dataclasses (`archwalk.render.options` and the other ``options`` modules) declare
each field with `option`; from that declaration come the command-line flags (`add_flags`,
`values_from_args`), the panel's slider ranges and drop-downs (`slider_range`, `choices_of`),
the checks of the settings file (`check_section`) and of ``set:`` events (`parse_text`), and
the options table of docs/user-guide.md (`markdown_table`).  Adding a setting is one `option`
line in its dataclass.

This module imports nothing else of archwalk, so every layer may use it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

TRUE_WORDS = ("true", "1", "on", "yes")
FALSE_WORDS = ("false", "0", "off", "no")


@dataclass(frozen=True)
class Option:
    """How one field is checked and shown.  ``kind`` is bool, int, float or str (``nullable``:
    None is allowed too); ``lo``/``hi`` an inclusive range in ``unit``; ``choices`` the allowed
    values; ``flag`` the command-line flag (a bool's ``--no-x`` flag turns it off, any other
    bool flag turns it on); ``panel``: whether the View section lists it among the effects;
    ``switch``: a choice option's (value of ``flag``, value of its ``--no-`` opposite), flags
    that take no argument, like a bool's (``--gi`` = on, ``--no-gi`` = off), so that they never
    take the next word, a model's file, for a value; ``legacy``: (old JSON value, value) pairs,
    what a settings file saved when the option had another type means now."""

    default: object
    kind: type
    nullable: bool = False
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None
    unit: str = ""
    label: str = ""
    help: str = ""
    flag: str | None = None
    metavar: str | None = None
    panel: bool = True
    switch: tuple | None = None
    legacy: tuple = ()

    def range_text(self) -> str:
        """``"0.05..3 m"``, ``"one of 512, 1024"`` or ``""`` (no limits)."""
        if self.choices is not None:
            return "one of " + ", ".join(map(str, self.choices))
        if self.lo is None and self.hi is None:
            return ""
        lo = "" if self.lo is None else f"{self.lo:g}"
        hi = "" if self.hi is None else f"{self.hi:g}"
        return f"{lo}..{hi}" + (f" {self.unit}" if self.unit else "")

    def problem(self, value) -> str | None:
        """Why ``value`` (already of the right type) is not allowed, or None."""
        if value is None:
            return None if self.nullable else "is missing"
        if self.choices is not None and value not in self.choices:
            return f"is not {self.range_text()}"
        if self.kind in (int, float):
            if not math.isfinite(value):
                return "is not a finite number"
            below = self.lo is not None and value < self.lo
            if below or (self.hi is not None and value > self.hi):
                return f"is out of range {self.range_text()}"
        return None


def option(default, *, kind: type | None = None, **declaration):
    """A dataclass field with default ``default`` carrying its `Option` (see there for the
    keywords).  ``kind`` defaults to the default's type (str for a None default)."""
    kind = kind or (str if default is None else type(default))
    spec = Option(default=default, kind=kind, nullable=default is None, **declaration)
    return dataclasses.field(default=default, metadata={"option": spec})


def spec_of(cls, name: str) -> Option:
    """The `Option` of field ``name`` of options dataclass ``cls``."""
    return {f.name: f for f in dataclasses.fields(cls)}[name].metadata["option"]


def specs(cls) -> list[tuple[str, Option]]:
    """(field name, `Option`) for every field of ``cls``, in declaration order."""
    return [(f.name, f.metadata["option"]) for f in dataclasses.fields(cls)]


def slider_range(cls, name: str) -> tuple[float, float]:
    """The panel slider's (lo, hi) for field ``name``: the declared range."""
    spec = spec_of(cls, name)
    if spec.lo is None or spec.hi is None:
        raise ValueError(f"{cls.__name__}.{name} has no range to make a slider from")
    return spec.lo, spec.hi


def choices_of(cls, name: str) -> tuple:
    """The allowed values of field ``name`` (a drop-down's entries)."""
    return spec_of(cls, name).choices or ()


# -- values from outside: JSON, text --------------------------------------------------------
def from_json(spec: Option, value):
    """(value, problem): a JSON value as the option's type, checked; problem None when fine."""
    if value is None:
        return value, spec.problem(None)
    for old, new in spec.legacy:
        if type(value) is type(old) and value == old:
            return new, None
    kind = spec.kind
    if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = float(value)
    elif kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
        return value, "is not a whole number"
    elif kind is float and not isinstance(value, float):
        return value, "is not a number"
    elif kind in (str, bool) and not isinstance(value, kind):
        return value, "is not " + ("true or false" if kind is bool else "text")
    return value, spec.problem(value)


def parse_text(spec: Option, text: str):
    """``text`` (a flag's argument, a ``set:`` event's value) as the option's value; ValueError
    with a message that starts after the value (e.g. "is out of range 4..64") otherwise."""
    word = str(text).strip()
    if spec.kind is bool:
        if word.lower() in TRUE_WORDS or word.lower() in FALSE_WORDS:
            return word.lower() in TRUE_WORDS
        raise ValueError("is not true or false")
    if spec.kind in (int, float):
        try:
            value = spec.kind(word)
        except ValueError:
            raise ValueError("is not a whole number" if spec.kind is int
                             else "is not a number") from None
    else:
        value = str(text)
    problem = spec.problem(value)
    if problem:
        raise ValueError(problem)
    return value


# -- command line --------------------------------------------------------------------------
class FlagError(ValueError):
    """A flag's bad value: ``flag`` and ``message`` (one line)."""

    def __init__(self, flag: str, message: str):
        self.flag, self.message = flag, message
        super().__init__(f"{flag}: {message}")


def flag_help(spec: Option) -> str:
    """A flag's help: the label, the range and the default."""
    if spec.kind is bool:
        return ("turn off: " if spec.flag.startswith("--no-") else "turn on: ") + spec.label
    limits = spec.range_text()
    default = "the file's own" if spec.default is None else f"{spec.default:g}" \
        if isinstance(spec.default, float) else str(spec.default)
    return f"{spec.label}" + (f", {limits}" if limits else "") + f" (default {default})"


def add_flags(parser, cls, names) -> None:
    """Add the flags of fields ``names`` of ``cls`` to ``parser`` (an ArgumentParser or a
    group).  Every flag defaults to None ("not given"); `values_from_args` reads them."""
    for name in names:
        spec = spec_of(cls, name)
        if spec.switch is not None:
            on, off = spec.switch
            parser.add_argument(spec.flag, dest=name, action="store_const", const=on,
                                default=None, help=f"{spec.label}: {on} (default "
                                                   f"{spec.default})")
            parser.add_argument("--no-" + spec.flag[2:], dest=name, action="store_const",
                                const=off, default=None, help=f"{spec.label}: {off}")
        elif spec.kind is bool:
            # the declared flag and its opposite (--gi / --no-gi): a saved setting can be
            # turned either way for one run
            off = spec.flag.startswith("--no-")
            opposite = "--" + spec.flag[5:] if off else "--no-" + spec.flag[2:]
            parser.add_argument(spec.flag, dest=name, action="store_false" if off else
                                "store_true", default=None, help=flag_help(spec))
            parser.add_argument(opposite, dest=name, action="store_true" if off else
                                "store_false", default=None,
                                help=("turn on: " if off else "turn off: ") + spec.label)
        else:
            parser.add_argument(spec.flag, dest=name, metavar=spec.metavar, default=None,
                                help=flag_help(spec))


def values_from_args(args, cls, names) -> dict:
    """{field: value} for the flags of ``names`` that ``args`` holds; `FlagError` for a bad one."""
    out = {}
    for name in names:
        given = getattr(args, name, None)
        if given is None:
            continue
        spec = spec_of(cls, name)
        if spec.kind is bool:
            out[name] = bool(given)
            continue
        try:
            out[name] = parse_text(spec, given)
        except ValueError as exc:
            raise FlagError(spec.flag, f"{str(given).strip()!r} {exc}") from None
    return out


# -- documentation -------------------------------------------------------------------------
def markdown_table(sections) -> str:
    """The options table of docs/user-guide.md for ``sections`` ((name, dataclass) pairs)."""
    lines = ["| section | field | default | allowed | flag | meaning |",
             "|---|---|---|---|---|---|"]
    for section, cls in sections:
        for name, spec in specs(cls):
            allowed = spec.range_text() or ("true / false" if spec.kind is bool else "any")
            if spec.nullable:
                allowed += ", or null"
            flag = f"`{spec.flag}`" if spec.flag else ""
            if spec.switch is not None:
                flag += f" / `--no-{spec.flag[2:]}`"
            text = " ".join(spec.help.split()).replace("|", "\\|") or spec.label
            lines.append(f"| `{section}` | `{name}` | `{spec.default!r}` | {allowed} | {flag} "
                         f"| {text} |")
    return "\n".join(lines) + "\n"
