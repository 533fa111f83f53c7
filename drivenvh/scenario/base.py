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
    """Unknown keys fail, values are validated (defaults too) and frozen after validation.

    A model's validator and serializer are built when it first validates or serializes
    (``defer_build``): a command validates a scenario and the few section defaults it fills in,
    and the models only nested in others never need their own (~35 of the ~45 for a run).
    """

    # allow_inf_nan=False: 1e400, .inf and .nan are refused in every numeric field
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False,
                              json_schema_extra=_describe_properties, defer_build=True)

    @classmethod
    def model_rebuild(cls, **kwargs: Any) -> bool | None:
        """Build the model's validator and serializer (pydantic calls this at a deferred model's first
        use), from its core schema kept on disk (:mod:`.schema_cache`) if there is one: pydantic
        reuses a core schema found in the class's own ``__pydantic_core_schema__`` as it is.

        Parameters
        ----------
        **kwargs : Any
            Passed on to :meth:`pydantic.BaseModel.model_rebuild`. [-]
        """
        if not cls.__pydantic_complete__ and not kwargs.get("force"):
            schema = schema_cache.cached_schema(cls)
            if schema is not None:
                cls.__pydantic_core_schema__ = schema
        return super().model_rebuild(**kwargs)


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
