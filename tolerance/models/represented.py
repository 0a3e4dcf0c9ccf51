"""Which vehicle fields each roll model represents, and the checks that keep a model from
leaving one out silently.

Every registered model declares, as `represents`, the vehicle fields (dotted paths; `*` for a
table row's index) whose values it flies, and as `settles` those it takes to have no lasting
effect by its own premise: the analytical program puts the incidence on its rolling trim at
every instant, so the entry incidence and transverse rates start a transient it takes as
damped. A field neither represented nor settled is one the model would ignore.

- A campaign is refused when a field it samples, or a vehicle value it flies away from the
  field's default, is not represented by the model that gives its answer (check_campaign);
  the screen may be blind to it when a truth model that represents it gives the answer, and
  the run says so (blind_screen).
- `simulate` and `critical` refuse a vehicle with such a value for the chosen model
  (check_vehicle).
Numerics and classifier settings are not vehicle fields: each model reads its own. The
built-in models' declarations are data (tolerance.models.declared.DECLARED), so that checking a campaign imports no
model and no numerics; each model holds its own as its `represents` and `settles`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from fnmatch import fnmatchcase
from types import SimpleNamespace

from tolerance.models.declared import DECLARED, EVERY_FIELD, VEHICLE_GROUPS
from tolerance.specs.loading import SpecError
from tolerance.specs.methods import answer_model, method_of
from tolerance.specs.vehicle import VehicleConfig, field_info, numeric_fields

# A field whose default (None) means "equal to another field": non-default only when it differs.
EQUAL_BY_DEFAULT = {"mass.yaw_inertia_slug_ft2": "mass.pitch_inertia_slug_ft2"}


def _matches(path: str, patterns: Iterable[str]) -> bool:
    return any(fnmatchcase(path, pattern) for pattern in patterns)


def represents(model, path: str) -> bool:
    """Whether `model` (a RollModel) flies the value of vehicle field `path`."""
    return _matches(path, model.represents)


def settles(model, path: str) -> bool:
    """Whether `model` takes a fixed value of `path` to have no lasting effect (RollModel.settles)."""
    return _matches(path, getattr(model, "settles", ()))


def is_vehicle_field(path: str) -> bool:
    return path.startswith(VEHICLE_GROUPS)


def non_default_fields(config: VehicleConfig, values: Mapping[str, float] | None = None) -> tuple[str, ...]:
    """The vehicle fields of `config` (with `values` in place of its own, a campaign's `set`)
    whose value is not the field's default; required fields (no default) are not listed."""
    current = {**numeric_fields(config), **(values or {})}
    out = []
    for path, value in current.items():
        if not is_vehicle_field(path):
            continue
        if path in EQUAL_BY_DEFAULT:
            if value != current.get(EQUAL_BY_DEFAULT[path], value):
                out.append(path)
            continue
        default = field_info(config, path).get_default(call_default_factory=True)
        if isinstance(default, (int, float)) and value != default:
            out.append(path)
    return tuple(out)


def declaration(name: str, external=None):
    """What model `name` declares (its `represents` and `settles`), without importing a built-in
    model: a model registered at run time, the external model `external` describes (every field
    unless it says), the built-in table; None for an external model not described here."""
    from tolerance.models import registry
    from tolerance.specs.external import EXTERNAL_MODEL

    if name in registry._added:
        return registry._added[name]
    if name == EXTERNAL_MODEL:
        if external is None:
            return None
        return SimpleNamespace(represents=EVERY_FIELD if external.represents is None else tuple(external.represents))
    return DECLARED.get(name) or registry.get_model(name, external)


def representing(path: str, external=None) -> list[str]:
    """The registered models that represent `path` (those whose declaration is known here)."""
    from tolerance.models.registry import model_names

    found = [(name, declaration(name, external)) for name in model_names()]
    return [name for name, declared in found if declared is not None and represents(declared, path)]


def _refusal(name: str, path: str, where: str, external, what_to_do: str) -> SpecError:
    others = ", ".join(representing(path, external)) or "none"
    return SpecError(
        f"`{where}`: the model `{name}` does not represent "
        + ("this field" if where == path else f"`{path}`") + " and would leave it out silently. "
        f"Models that represent it: {others}; {what_to_do}"
    )


def check_vehicle(model, config: VehicleConfig) -> None:
    """SpecError naming the first vehicle field whose value is not its default and that `model`
    neither represents nor settles (`simulate` and `critical` with `--model`)."""
    for path in non_default_fields(config):
        if not (represents(model, path) or settles(model, path)):
            raise _refusal(model.name, path, path, None, "choose one of them with --model, or leave the field at its default")


def touched_fields(campaign, vehicle: VehicleConfig) -> dict[str, tuple[str, bool]]:
    """Vehicle field -> (where the campaign touches it, whether it is sampled): its tolerances
    (a `fixed` one is a value, not a sample) and the non-default values it flies."""
    out = {}
    for path in non_default_fields(vehicle, campaign.set):
        out[path] = (f"set.{path}" if path in campaign.set else path, False)
    for key, dist in campaign.tolerances.items():
        for path in dist.fields(key):
            out[path] = (f"tolerances.{key}", dist.varies)
    return out


def _blind(model, touched: Mapping[str, tuple[str, bool]]) -> list[tuple[str, str]]:
    """(field, where) of the touched fields `model` would leave out: not represented, and
    sampled or not settled."""
    return [(path, where) for path, (where, sampled) in touched.items()
            if not represents(model, path) and (sampled or not settles(model, path))]  # fmt: skip


def check_flies(campaign, vehicle: VehicleConfig, name: str, role: str) -> None:
    """SpecError naming the first field the campaign touches (touched_fields) that model `name`
    would leave out, and the models that represent it; `role` says what the model's figures are
    (the campaign's answer, its sensitivity indices...)."""
    external = campaign.models.external
    model = declaration(name, external)
    blind = _blind(model, touched_fields(campaign, vehicle))
    if blind:
        path, where = blind[0]
        raise _refusal(name, path, where, external, f"{role} comes from `{name}`: make one of them the truth (a screen "
                       "blind to the field is allowed beside it) or the model asked for, or drop it")  # fmt: skip


def check_campaign(campaign, vehicle: VehicleConfig) -> None:
    """check_flies for the model that gives the campaign's answer (answer_model)."""
    check_flies(campaign, vehicle, answer_model(campaign), "its answer")


def blind_screen(campaign, vehicle: VehicleConfig) -> tuple[str, ...]:
    """The touched fields the screen leaves out while another model gives the answer (empty
    when the screen gives it: check_campaign refuses those)."""
    method = method_of(campaign)
    if method.sampled_model(campaign) != campaign.models.screen or answer_model(campaign) == campaign.models.screen:
        return ()  # the screen is not run (importance sampling of the truth), or gives the answer
    screen = declaration(campaign.models.screen, campaign.models.external)
    return tuple(path for path, _ in _blind(screen, touched_fields(campaign, vehicle)))
