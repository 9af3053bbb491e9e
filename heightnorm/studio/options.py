"""The studio's controls, described once: taken from the real ``heightnorm normal`` parser.

Every control of the page is one option of ``heightnorm normal``: its flag, default, choices and
help text are read from the argparse action that the CLI itself uses (:func:`normal_parser`), so
the page, the command line it shows and the CLI cannot drift apart. Only the slider ranges are
added here (:data:`CONTROLS`). The page receives :func:`describe` as JSON; settings come back as
a JSON object that :func:`parse_settings` validates with each option's own argparse ``type``;
:func:`command_argv` writes the command line that reproduces them.
"""

from __future__ import annotations

import argparse
import math
import shlex

__all__ = ["CONTROLS", "command_argv", "command_line", "default_settings", "describe",
           "library_options", "normal_parser", "parse_settings"]

#: The options of ``heightnorm normal`` the page offers (argparse ``dest`` -> slider hints), in
#: page order. Options about files and batches (-o, --out-dir, --suffix, --format, --jobs, ...)
#: are not settings of the map; --alpha and --png-compression keep their CLI defaults.
CONTROLS: dict[str, dict] = {
    "source": {},
    "srgb": {},
    "invert": {},
    "strength": {"min": -32.0, "max": 32.0, "step": 0.1},
    "filter": {},
    "edge": {},
    "convention": {},
    "invert_x": {},
    "invert_y": {},
    "dequantize": {},
    "flatten": {"min": 0.0, "max": 256.0, "step": 0.5},
    "blur": {"min": 0.0, "max": 16.0, "step": 0.1},
    "detail": {"min": -2.0, "max": 4.0, "step": 0.05},
    "bits": {},
}

#: ``dest`` -> keyword of :func:`heightnorm.normal_map` where the names differ.
_LIBRARY_NAMES: dict[str, str] = {}
#: Numbers for which 0 means "off", the same as leaving the option out (its default None).
_ZERO_IS_OFF = {"flatten"}

_parser_cache: dict[str, argparse.ArgumentParser] = {}


def normal_parser() -> argparse.ArgumentParser:
    """The ``heightnorm normal`` sub-parser of the real CLI (built once)."""
    if "normal" not in _parser_cache:
        from ..cli import build_parser
        top = build_parser()
        sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
        _parser_cache["top"] = top
        _parser_cache["normal"] = sub.choices["normal"]
    return _parser_cache["normal"]


def _actions() -> dict[str, argparse.Action]:
    found = {a.dest: a for a in normal_parser()._actions}
    missing = [d for d in CONTROLS if d not in found]
    if missing:
        raise RuntimeError(f"heightnorm normal has no option for {missing}")
    return {d: found[d] for d in CONTROLS}


def _groups() -> dict[str, str]:
    names = {}
    for group in normal_parser()._action_groups:
        for action in group._group_actions:
            names[action.dest] = group.title
    return names


def _flag(action: argparse.Action) -> str:
    return max(action.option_strings, key=len)


def _kind(action: argparse.Action) -> str:
    if isinstance(action, argparse._StoreTrueAction):
        return "flag"
    if isinstance(action, argparse._StoreConstAction) or action.choices is not None:
        return "choice"
    if action.metavar == "W0,W1,W2,W3":
        return "bands"
    return "number"


def _help(action: argparse.Action) -> str:
    """The help text as ``--help`` prints it (argparse's own %-expansion)."""
    params = dict(vars(action), prog="heightnorm normal")
    for name in list(params):
        if params[name] is argparse.SUPPRESS:
            del params[name]
        elif hasattr(params[name], "__name__"):
            params[name] = params[name].__name__
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    return (action.help or "") % params


def _choices(action: argparse.Action) -> list:
    if isinstance(action, argparse._StoreConstAction):
        return [action.default, action.const]
    return list(action.choices)


def describe() -> list[dict]:
    """The controls as JSON-ready dicts, in page order.

    Each has ``dest``, ``flag`` (the long option), ``kind`` ("flag", "choice", "number" or
    "bands"), ``default``, ``help`` (the CLI's help text), ``group`` (the CLI's option group),
    and for choices ``choices``, for numbers and bands ``min``/``max``/``step`` (slider range;
    any value the CLI accepts can be typed), for ``--directx`` also ``const``.

    Examples
    --------
    >>> from heightnorm.studio.options import describe
    >>> strength = next(c for c in describe() if c["dest"] == "strength")
    >>> strength["flag"], strength["default"], strength["kind"]
    ('--strength', 8.0, 'number')
    """
    groups = _groups()
    out = []
    for dest, action in _actions().items():
        kind = _kind(action)
        item = {"dest": dest, "flag": _flag(action), "kind": kind, "default": action.default,
                "help": _help(action), "group": groups.get(dest, ""),
                "metavar": action.metavar}
        if kind == "choice":
            item["choices"] = _choices(action)
            if isinstance(action, argparse._StoreConstAction):
                item["const"] = action.const
        item.update(CONTROLS[dest])
        out.append(item)
    return out


def default_settings() -> dict:
    """dest -> default of every control (the CLI's defaults)."""
    return {dest: action.default for dest, action in _actions().items()}


def _number_text(value: float) -> str:
    """The shortest text that reads back as the same float (``4.0`` -> ``4``)."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _argument_text(kind: str, value) -> str:
    if kind == "bands":
        return ",".join(_number_text(v) for v in value)
    if kind == "number":
        return _number_text(value)
    return str(value)


def _real(dest: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{dest}: expected a finite number, not {value!r}")
    return float(value)


def parse_settings(values: dict | None) -> dict:
    """Validate settings from the page: dest -> value, missing ones take the CLI default.

    Each value is turned into the text the CLI would receive and checked by that option's own
    argparse ``type`` and ``choices``, so the page accepts exactly what the CLI accepts.

    Raises
    ------
    ValueError
        Naming the option (``--strength: ...``) or an unknown setting.

    Examples
    --------
    >>> from heightnorm.studio.options import parse_settings
    >>> parse_settings({"strength": 2.5, "filter": "scharr3"})["strength"]
    2.5
    >>> parse_settings({"blur": -1})
    Traceback (most recent call last):
    ...
    ValueError: --blur: must be a sigma in pixels from 0 to 1000, not -1.0
    """
    values = {} if values is None else values
    if not isinstance(values, dict):
        raise ValueError(f"settings must be an object, not {type(values).__name__}")
    actions = _actions()
    unknown = sorted(set(values) - set(actions))
    if unknown:
        raise ValueError(f"unknown settings {unknown}; known: {', '.join(actions)}")
    settings = default_settings()
    for dest, value in values.items():
        action = actions[dest]
        flag, kind = _flag(action), _kind(action)
        if kind == "flag":
            if not isinstance(value, bool):
                raise ValueError(f"{flag}: expected true or false, not {value!r}")
            settings[dest] = value
            continue
        if value is None and action.default is None:
            settings[dest] = None
            continue
        if kind == "bands":
            if not isinstance(value, (list, tuple)) or len(value) != 4:
                raise ValueError(f"{flag}: expected 4 weights W0,W1,W2,W3, not {value!r}")
            value = [_real(flag, v) for v in value]
        elif kind == "number" or isinstance(value, (int, float)):
            value = _real(flag, value)
            if value.is_integer() and action.type is int:
                value = int(value)
        elif not isinstance(value, str):
            raise ValueError(f"{flag}: expected text, not {value!r}")
        if isinstance(action, argparse._StoreConstAction):
            if value not in (action.default, action.const):
                raise ValueError(f"{flag}: expected {action.default!r} or {action.const!r}, "
                                 f"not {value!r}")
            settings[dest] = value
            continue
        text = _argument_text(kind, value)
        try:
            parsed = action.type(text) if action.type is not None else text
        except (argparse.ArgumentTypeError, ValueError) as exc:
            raise ValueError(f"{flag}: {exc}") from None
        if action.choices is not None and parsed not in action.choices:
            raise ValueError(f"{flag}: invalid choice {value!r} (choose from "
                             f"{', '.join(map(str, action.choices))})")
        if dest in _ZERO_IS_OFF and parsed == 0:
            parsed = action.default
        settings[dest] = parsed
    return settings


def command_argv(settings: dict) -> list[str]:
    """The ``heightnorm normal`` options (after the input) that reproduce ``settings``: only
    those that differ from the CLI defaults, in page order.

    Examples
    --------
    >>> from heightnorm.studio.options import command_argv, parse_settings
    >>> command_argv(parse_settings({"strength": -2.5, "convention": "directx", "blur": 1}))
    ['--strength=-2.5', '--directx', '--blur', '1']
    """
    argv = []
    for dest, action in _actions().items():
        value = settings.get(dest, action.default)
        if value == action.default or (dest in _ZERO_IS_OFF and value == 0):
            continue
        flag, kind = _flag(action), _kind(action)
        if kind == "flag" or isinstance(action, argparse._StoreConstAction):
            argv.append(flag)
            continue
        text = _argument_text(kind, value)
        if text.startswith("-"):
            argv.append(f"{flag}={text}")  # argparse would take '-x,...' for an option
        else:
            argv += [flag, text]
    return argv


def command_line(input_name: str, settings: dict, *, out_dir: str | None = None) -> str:
    """The whole shell command, quoted for a POSIX shell.

    Examples
    --------
    >>> from heightnorm.studio.options import command_line, parse_settings
    >>> command_line("my rock.png", parse_settings({"strength": 4}))
    "heightnorm normal 'my rock.png' --strength 4"
    """
    words = ["heightnorm", "normal", input_name]
    if out_dir is not None:
        words += ["--out-dir", out_dir]
    return shlex.join(words + command_argv(settings))


def library_options(settings: dict) -> dict:
    """Keyword arguments of :func:`heightnorm.normal_map` (and ``convert_file``) for
    ``settings``, as ``heightnorm normal`` passes them."""
    return {_LIBRARY_NAMES.get(dest, dest): value for dest, value in settings.items()}
