"""Laws from outside the package: a Python file (``--law-file``) or an installed package.

A law file is any Python file defining subclasses of :class:`~redundancy.laws.base.Law`
with a ``name``; :func:`load_law_file` runs it and registers each such class
defined there (not those it imports) beside the built-in laws, so they run by
name everywhere a built-in law does. An installed package registers its laws
through the entry-point group ``redundancy.laws``, each entry naming a Law class
or a module whose Law classes are registered::

    [project.entry-points."redundancy.laws"]
    my_torque_min = "my_package.laws:MyTorqueMin"

:func:`load_entry_point_laws` reads them (the CLI at its start,
:func:`~redundancy.laws.make_law` for a name it does not know).

A sweep's worker processes see a file's laws too: each job carries the
file's text (:class:`LawFile`) and the worker loads it once.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from ..exceptions import InvalidInput
from .base import Law

#: The entry-point group installed packages register laws in.
ENTRY_POINT_GROUP = "redundancy.laws"

#: How the ``source`` of an entry point's law begins.
ENTRY_POINT_SOURCE = "entry point "


@dataclass(frozen=True)
class LawFile:
    """A law file's path and text: what a worker process needs to load its laws.

    Attributes:
        path: The file's absolute path (named in messages, and in tracebacks).
        text: Its Python source.
    """

    path: str
    text: str

    @property
    def digest(self) -> str:
        """SHA-256 of the text (hex): a sweep's manifest records it, so an edited file is seen."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    @classmethod
    def read(cls, path: str | Path) -> LawFile:
        """The file at ``path``.

        Raises:
            InvalidInput: If it cannot be read.
        """
        resolved = Path(path).expanduser().resolve()
        try:
            return cls(str(resolved), resolved.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as err:
            raise InvalidInput(f"--law-file {path}: cannot read it ({err})") from err


#: Laws loaded from files: (path, digest) -> the classes it defined, so a file loads once.
_LOADED: dict[tuple[str, str], tuple[type[Law], ...]] = {}

#: The file each file law came from, by law name (for the sweep's jobs).
_FILE_OF: dict[str, LawFile] = {}

_entry_points_loaded = False


def load_law_file(path: str | Path | LawFile) -> tuple[type[Law], ...]:
    """Run a Python file and register the laws it defines; the same file again is a no-op.

    Returns:
        The law classes the file defines, in the order it defines them.

    Raises:
        InvalidInput: If the file cannot be read or run (naming the error), defines no law,
            defines a law without a torque, or a law whose name is taken.
    """
    law_file = path if isinstance(path, LawFile) else LawFile.read(path)
    key = (law_file.path, law_file.digest)
    if key in _LOADED:
        return _LOADED[key]
    module = _run_module(law_file)
    laws = tuple(
        value
        for value in vars(module).values()
        if isinstance(value, type)
        and issubclass(value, Law)
        and value.__module__ == module.__name__
        and value.name
    )
    if not laws:
        raise InvalidInput(
            f"law file {law_file.path} defines no law: define a subclass of redundancy.Law "
            "with a name and a method torque(self, terms, xdd)"
        )
    for law in laws:
        law.source = law_file.path
    _register_all(laws, law_file.path)
    _LOADED[key] = laws
    for law in laws:
        _FILE_OF[law.name] = law_file
    return laws


def _run_module(law_file: LawFile) -> ModuleType:
    """The file run as a module of its own (a name no other file gets)."""
    name = "redundancy_law_file_" + hashlib.sha1(law_file.path.encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_loader(name, loader=None, origin=law_file.path)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    module.__file__ = law_file.path
    sys.modules[name] = module  # dataclasses and pickling look their module up there
    try:
        code = compile(law_file.text, law_file.path, "exec")
        exec(code, vars(module))
    except Exception as err:  # any error of the user's file: named, with its file
        del sys.modules[name]
        raise InvalidInput(
            f"law file {law_file.path} does not load: {type(err).__name__}: {err}"
        ) from err
    return module


def _register_all(laws: tuple[type[Law], ...], source: str) -> None:
    """Register each law, refusing a name taken (by another law or twice in ``laws``); a
    law of the same source (a file loaded again after an edit) replaces its old version.

    Raises:
        InvalidInput: Naming the law, ``source`` and where the name is taken.
    """
    from . import LAWS

    names = [law.name for law in laws]
    for law in laws:
        if names.count(law.name) > 1:
            raise InvalidInput(f"{source} defines two laws named {law.name!r}; rename one")
        taken = LAWS.get(law.name)
        if taken is not None and taken is not law and taken.source != source:
            where = f" (from {taken.source})" if taken.source else " (a built-in law)"
            raise InvalidInput(
                f"law {law.name!r} of {source}: the name is taken by another law{where}; "
                "give it another name"
            )
        if not law.defines_torque():
            raise InvalidInput(
                f"law {law.name!r} of {source} defines no torque: give it a method "
                "torque(self, terms, xdd) returning the joint torque [N m]"
            )
    for law in laws:
        LAWS[law.name] = law


def law_file_of(name: str) -> LawFile | None:
    """The file a law was loaded from, or None (a built-in or entry-point law)."""
    return _FILE_OF.get(name)


def load_entry_point_laws() -> tuple[type[Law], ...]:
    """Register the laws installed packages declare in the ``redundancy.laws`` group (once).

    Returns:
        The laws registered by this call (empty after the first).

    Raises:
        InvalidInput: If an entry point does not load, names no Law, or a name is taken.
    """
    global _entry_points_loaded
    if _entry_points_loaded:
        return ()
    from importlib.metadata import entry_points

    found: list[type[Law]] = []
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        source = f"{ENTRY_POINT_SOURCE}{entry.name} = {entry.value}"
        try:
            value = entry.load()
        except Exception as err:  # a broken plugin: named, never a traceback
            raise InvalidInput(f"{source} does not load: {type(err).__name__}: {err}") from err
        if isinstance(value, ModuleType):
            laws = tuple(
                item
                for item in vars(value).values()
                if isinstance(item, type)
                and issubclass(item, Law)
                and item.__module__ == value.__name__
                and item.name
            )
        elif isinstance(value, type) and issubclass(value, Law) and value.name:
            laws = (value,)
        else:
            raise InvalidInput(f"{source} is not a Law subclass with a name (got {value!r})")
        for law in laws:
            law.source = law.source or source
        _register_all(laws, source)
        found.extend(laws)
    _entry_points_loaded = True  # after every entry loaded: a broken one is named each time
    return tuple(found)


__all__ = [
    "ENTRY_POINT_GROUP",
    "ENTRY_POINT_SOURCE",
    "LawFile",
    "law_file_of",
    "load_entry_point_laws",
    "load_law_file",
]
