"""Reading the resolved case dict that every snapshot stores (``meta["case"]``,
also the ``case`` of a run's metrics.json) through :class:`CaseView`.

The measurements take their geometry and numerics from it by attribute
(``view.numerics.dx``, ``view.bodies[k].velocity``,
``view.materials[name].rho0``), so that a setting's name is spelled where it
is declared and not again here; a missing entry is a one-line
:class:`~sphpetsc.errors.CaseError` naming it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

# (imported for their declarations: the defaults of _DEFAULTED's settings)
import sphpetsc.core.walls  # noqa: F401  (declares walls)
import sphpetsc.materials.library  # noqa: F401  (declares materials)
import sphpetsc.schemes  # noqa: F401  (declares numerics: the schemes', the kernel's, the pair list's)
import sphpetsc.schemes.timestep  # noqa: F401  (declares numerics: the time step's)
from sphpetsc.errors import CaseError
from sphpetsc.settings import DECLARED, plain

__all__ = ["CaseView", "named_body"]

_ABSENT = object()
#: the sections whose declared defaults a view falls back on: all declared
#: by the layers below (imported above; numerics.dx, the case parser's, has none)
_DEFAULTED = ("numerics", "materials", "walls")
#: the case's tables of tables by name (``[materials.NAME]``): each is of the section itself
_NAMED_TABLES = ("materials",)


class CaseView(Mapping):
    """A read-only view of a stored case dict, or of one of its tables.

    ``view.key`` (or ``view[key]``) is the stored value: a table as a
    CaseView, a list of tables (``bodies``, ``walls``) as a tuple of them,
    anything else (an empty list too) as stored. A key the dict leaves out
    reads, in the sections of :data:`_DEFAULTED`, as the default its setting
    is declared with (sphpetsc.settings.DECLARED) when that is not None: a
    run written before the setting existed lacks it. Otherwise it is a
    CaseError ``[<run file>: ]<where>.<key> missing: needed for the
    measurements`` (``source``, the run file, when known).

    The resolved case leaves out the optional settings that are unset (None);
    read those with :meth:`get`. The case parser's sections (``measure``,
    ``bodies``: sphpetsc.setup, above this layer) have no fallback: their
    declarations are not here unless the parser happens to be imported.
    """

    __slots__ = ("_data", "_where", "_sections", "_source")

    def __init__(self, data: Mapping, where: str = "case", sections: Sequence[str] = (),
                 source: Path | str | None = None) -> None:
        if not isinstance(data, Mapping):
            raise CaseError(f"{f'{source}: ' if source else ''}{where} is not a table (got {type(data).__name__})")
        self._data = data
        self._where = where
        self._sections = tuple(sections)
        self._source = None if source is None else str(source)

    @classmethod
    def of(cls, case: Mapping, source: Path | str | None = None) -> "CaseView":
        """``case`` itself if it is a CaseView, else a view of the case dict."""
        return case if isinstance(case, CaseView) else cls(case, source=source)

    # -- reading ------------------------------------------------------------------
    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        return self[key]

    def __getitem__(self, key: str) -> Any:
        if key in self._data:
            return self._child(key, self._data[key])
        default = self._declared_default(key)
        if default is _ABSENT:
            raise CaseError(f"{self._source + ': ' if self._source else ''}{self._where}.{key} missing: "
                            f"needed for the measurements")
        return default

    def get(self, key: str, default: Any = None) -> Any:
        """The stored value of ``key`` (as :meth:`__getitem__`), ``default`` when the dict leaves it out."""
        return self._child(key, self._data[key]) if key in self._data else default

    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"CaseView({self._where}: {dict(self._data)!r})"

    # -- the parts ----------------------------------------------------------------
    def _declared_default(self, key: str) -> Any:
        for section in self._sections:
            if section not in _DEFAULTED:
                continue
            setting = DECLARED.get(section, {}).get(key)
            if setting is not None and not setting.required and setting.default is not None \
                    and setting.default_from is None:
                return plain(setting.default)
        return _ABSENT

    def _child(self, key: str, value: Any) -> Any:
        top = self._where == "case"
        where = key if top else f"{self._where}.{key}"
        if top:
            sections = (key,)
        elif self._where in _NAMED_TABLES:
            sections = self._sections
        else:
            sections = tuple(f"{s}.{key}" for s in self._sections)
        if isinstance(value, Mapping):
            return CaseView(value, where, sections, self._source)
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, Mapping) for v in value):
            # a list of tables: bodies[<name>] (or by index), walls[<index>]
            return tuple(CaseView(v, f"{where}[{v.get('name', k)}]", sections, self._source)
                         for k, v in enumerate(value))
        return value


def named_body(case: CaseView, name: str) -> tuple[int, CaseView]:
    """(body id, body view) of the body called ``name`` in the case's
    ``bodies`` list: its index there unless the dict carries an ``"id"``."""
    bodies = case.get("bodies")
    if not isinstance(bodies, tuple) or not bodies:
        raise CaseError("case has no 'bodies' list")
    for i, b in enumerate(bodies):
        if b.name == name:
            return int(b.get("id", i)), b
    raise CaseError(f"measure: no body named {name!r} (bodies: {[b.name for b in bodies]})")
