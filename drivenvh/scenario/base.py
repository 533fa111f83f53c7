"""The one base model every scenario section derives from."""

from collections.abc import Callable
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict

from drivenvh.scenario import schema_cache

M = TypeVar("M", bound=BaseModel)


def _describe_properties(schema: dict[str, Any], cls: type) -> None:
    """Every property of the JSON Schema gets a ``description`` (editor hover help).

    An optional quantity (``Q(...) | None``) carries its description and unit on the union
    member; lift them onto the property. A variant's ``type`` tag says which variant it selects.
    """
    for name, prop in schema.get("properties", {}).items():
        if "description" in prop:
            continue
        for member in prop.get("anyOf", []):
            if isinstance(member, dict) and "description" in member:
                prop["description"] = member["description"]
                if "units" in member:
                    prop.setdefault("units", member["units"])
                break
        else:
            if name == "type" and "const" in prop:
                prop["description"] = f"Variant tag: `type: {prop['const']}` selects {cls.__name__}."


class StrictModel(BaseModel):
    """Unknown keys fail, values are validated (defaults too) and frozen after validation."""

    # allow_inf_nan=False: 1e400, .inf and .nan are refused in every numeric field
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False,
                              json_schema_extra=_describe_properties)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Give a scenario model its core schema from the on-disk cache (:mod:`.schema_cache`),
        before pydantic would generate it from the fields; pydantic reuses it as it is."""
        super().__init_subclass__(**kwargs)
        schema = schema_cache.cached_schema(cls)
        if schema is not None:
            cls.__pydantic_core_schema__ = schema


def default_of(model: type[M]) -> Callable[[], M]:
    """``default_factory`` of a section or sub-model field: builds ``model()`` with its defaults.

    A plain function rather than the class itself: pydantic inspects a factory's signature (does it
    take the validated data?), and a model class's signature is generated from all of its fields,
    once per class, at every start of the program.

    Parameters
    ----------
    model : type
        The pydantic model whose default instance the field gets. [-]
    """
    return _DefaultOf(model)


class _DefaultOf:
    """``model()`` as a callable that pickles (by the class's name) into the cached core schema."""

    __slots__ = ("model",)

    def __init__(self, model: type[BaseModel]):
        self.model = model

    def __call__(self) -> Any:
        return self.model()
