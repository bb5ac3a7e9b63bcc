"""Study configuration: validation against the JSON schema (defaults filled in) and the run matrix.

The matrix has three levels, each shared by everything above it, so identical upstream work runs once:

- a *sample* (contact model × PSD × density × preparation friction × seed) is prepared by radius expansion;
- a *state* is a sample isotropically compressed to a target stress, optionally wetted at a suction;
- a *run* shears one state to the target axial strain.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from ftmodes import layout

# package data (pyproject.toml): the one copy of the schema, which the workflow validates against too
SCHEMA_PATH = Path(str(resources.files("ftmodes") / "config.schema.yaml"))


class ConfigError(ValueError):
    """The configuration is invalid; the message names the offending key."""


def _with_defaults(validator_class):
    """A validator class that fills in schema defaults before validating (jsonschema FAQ recipe)."""
    validate_properties = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if "default" in subschema and name not in instance:
                    instance[name] = copy.deepcopy(subschema["default"])
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": set_defaults})


def _key_path(error: jsonschema.ValidationError) -> str:
    parts: list[str] = []
    for part in error.absolute_path:
        parts.append(f"[{part}]" if isinstance(part, int) else (("." if parts else "") + str(part)))
    path = "".join(parts)
    if error.validator == "required":
        missing = error.message.split("'")[1] if "'" in error.message else "?"
        path = f"{path}.{missing}" if path else missing
    if error.validator == "additionalProperties" and "'" in error.message:
        extra = error.message.split("'")[1]
        path = f"{path}.{extra}" if path else extra
    return path or "<top level>"


def name_pattern() -> str:
    """The pattern of every name the config gives (a PSD's, a density's): the schema's ``$defs.name``."""
    return _schema_for_defaults()["$defs"]["name"]["pattern"]


def _message(error: jsonschema.ValidationError) -> str:
    """The error's message; a bad name says why names are restricted (the bare regex mismatch does not)."""
    if error.validator in ("pattern", "maxLength") and error.schema.get("pattern") == name_pattern():
        kind = "name" if "propertyNames" in error.relative_schema_path else "value"
        return (f"{kind} {error.instance!r} is not a valid name: names become ids, paths under results_dir and "
                f"LIGGGHTS input, so they hold only lower-case letters, digits and _, start with a letter and "
                f"have at most {error.schema.get('maxLength')} characters ({error.schema['pattern']})")
    return error.message


#: libyaml's safe loader where PyYAML has it (its wheels do): the same documents as the pure-Python one in a
#: ninth of the time; the schema is read at every Snakefile parse, config validation and status call
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _load_yaml(text: str) -> Any:
    return yaml.load(text, Loader=_YAML_LOADER)


@functools.lru_cache(maxsize=1)
def _schema_for_defaults() -> dict:
    """The schema as read once per process (read-only: callers that may change it take load_schema's copy)."""
    return _load_yaml(SCHEMA_PATH.read_text())


def load_schema() -> dict:
    """The config schema, a copy of its one reading (validation fills defaults into what it is given)."""
    return copy.deepcopy(_schema_for_defaults())


def schema_default(key_path: str) -> Any:
    """The schema's default of a dotted key (``"analysis.critical_window_strain"``): what a reader of a
    partial config (an old run's stored settings, a hand-made test matrix) falls back to. The schema is
    read once (readers call this per row); the default is a copy."""
    node: dict = _schema_for_defaults()
    for name in key_path.split("."):
        try:
            node = node["properties"][name]
        except KeyError:
            raise ConfigError(f"{key_path}: no such key in {SCHEMA_PATH.name}") from None
    if "default" not in node:
        raise ConfigError(f"{key_path}: {SCHEMA_PATH.name} gives it no default")
    return copy.deepcopy(node["default"])


def _resolved(schema: dict) -> dict:
    """``schema`` with a local ``$ref`` (``#/$defs/<name>``) replaced by what it names (its siblings kept)."""
    ref = schema.get("$ref")
    if not isinstance(ref, str) or not ref.startswith("#/$defs/"):
        return schema
    target = _schema_for_defaults()["$defs"][ref.removeprefix("#/$defs/")]
    return {**target, **{k: v for k, v in schema.items() if k != "$ref"}}


def _coerce_numbers(instance: Any, schema: dict) -> Any:
    """Turn numeric strings into numbers where the schema wants a number.

    ``snakemake --config suctions_kpa=[20,50]`` hands list items over as strings; a value that is not a
    number stays a string and fails validation with the key named.
    """
    schema = _resolved(schema)
    kind = schema.get("type")
    kinds = set(kind) if isinstance(kind, list) else {kind}
    if isinstance(instance, str) and kinds & {"number", "integer"}:
        try:
            value = _load_yaml(instance)
        except yaml.YAMLError:
            return instance
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return value
        return instance
    if isinstance(instance, list) and isinstance(schema.get("items"), dict):
        return [_coerce_numbers(item, schema["items"]) for item in instance]
    if isinstance(instance, dict):
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        out = {}
        for key, value in instance.items():
            sub = props.get(key, extra if isinstance(extra, dict) else {})
            out[key] = _coerce_numbers(value, sub)
        return out
    return instance


def validate_config(raw: dict[str, Any]) -> dict[str, Any]:
    """Return a validated deep copy of ``raw`` with defaults filled in, or raise ConfigError naming the key."""
    if not isinstance(raw, dict):
        raise ConfigError("config: the top level must be a mapping")
    schema = load_schema()
    config = _coerce_numbers(copy.deepcopy(raw), schema)
    validator_class = _with_defaults(jsonschema.validators.validator_for(schema))
    validator = validator_class(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"config key '{_key_path(e)}': {_message(e)}" for e in errors]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines))
    _check_semantics(config)
    return _schema_ordered(config, schema)


def _schema_ordered(instance: Any, schema: dict) -> Any:
    """``instance`` with every mapping's keys in the schema's order (keys it does not name after them, as
    given). Snakemake records a rule's params by their repr, in which key order counts: a config that names
    a key (a raised cap, a default spelled out) would otherwise move it ahead of the defaults filled in after
    it and re-run every finished stage (rerun-triggers: params) although no value changed. A config in the
    schema's order (config/config.yaml) is left as it was."""
    if isinstance(instance, dict):
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        names = [k for k in props if k in instance] + [k for k in instance if k not in props]
        return {k: _schema_ordered(instance[k], props.get(k, extra if isinstance(extra, dict) else {}))
                for k in names}
    if isinstance(instance, list) and isinstance(schema.get("items"), dict):
        return [_schema_ordered(item, schema["items"]) for item in instance]
    return instance


def _check_semantics(config: dict[str, Any]) -> None:
    """Rules JSON schema cannot express."""
    for name, psd in config["psds"].items():
        if psd["min_ratio"] >= psd["max_ratio"]:
            raise ConfigError(f"config key 'psds.{name}': min_ratio ({psd['min_ratio']}) must be "
                              f"smaller than max_ratio ({psd['max_ratio']})")
    for study in ("dry", "wet"):
        for index, psd in enumerate(config["studies"][study]["psds"]):
            if psd not in config["psds"]:
                raise ConfigError(f"config key 'studies.{study}.psds[{index}]': unknown PSD '{psd}' "
                                  f"(defined: {', '.join(sorted(config['psds']))})")
    lo, hi = config["analysis"]["pdf_range"]
    if lo >= hi:
        raise ConfigError(f"config key 'analysis.pdf_range': lower bound {lo} must be below {hi}")
    retention_laws = config["studies"]["retention"]["models"] if config["studies"]["retention"]["enabled"] else []
    if "exact" in bridge_laws(config) + retention_laws and config["capillary"]["contact_angle_deg"] >= 90:
        raise ConfigError("config key 'capillary.model': the exact bridge needs capillary.contact_angle_deg < 90 "
                          f"(got {config['capillary']['contact_angle_deg']})")
    laws = bridge_laws(config)
    for law, suctions in config["capillary"].get("model_suctions_kpa", {}).items():
        if law not in laws:
            raise ConfigError(f"config key 'capillary.model_suctions_kpa.{law}': '{law}' is not in capillary.model "
                              f"({', '.join(laws)})")
        for index, suction in enumerate(suctions):
            if not any(math.isclose(float(suction), float(s)) for s in config["suctions_kpa"]):
                raise ConfigError(f"config key 'capillary.model_suctions_kpa.{law}[{index}]': {suction} kPa is not "
                                  f"one of suctions_kpa ({', '.join(str(s) for s in config['suctions_kpa'])})")
    models = config["studies"]["dry"]["contact_models"]
    for model in config["studies"]["dry"].get("model_seeds", {}):
        if model not in models:
            raise ConfigError(f"config key 'studies.dry.model_seeds.{model}': '{model}' is not in "
                              f"studies.dry.contact_models ({', '.join(models)})")
    _check_prep_frictions(config)
    target = config["shear"]["target_axial_strain"]
    for index, strain in enumerate(config["shear"]["snapshot_strains"]):
        if strain > target + 1e-12:
            raise ConfigError(f"config key 'shear.snapshot_strains[{index}]': {strain} exceeds "
                              f"shear.target_axial_strain ({target})")


def _prepared_psds(config: dict[str, Any]) -> dict[tuple[str, str], set[str]]:
    """The PSDs the studies prepare samples of, per (density, contact model)."""
    studies = config["studies"]
    used: dict[tuple[str, str], set[str]] = {}
    if studies["dry"]["enabled"]:
        for model in studies["dry"]["contact_models"]:
            for density in studies["dry"]["densities"]:
                used.setdefault((density, model), set()).update(studies["dry"]["psds"])
    # the retention curve wets the wet study's compressed states, whether or not the wet study shears them
    if studies["wet"]["enabled"] or studies["retention"]["enabled"]:
        for density in studies["wet"]["densities"]:
            used.setdefault((density, studies["wet"]["contact_model"]), set()).update(studies["wet"]["psds"])
    return used


def _check_prep_frictions(config: dict[str, Any]) -> None:
    """A per-PSD preparation friction names only defined PSDs and every PSD the studies prepare with it."""
    used = _prepared_psds(config)
    for density, models in config["preparation"]["friction"].items():
        for model, value in models.items():
            if not isinstance(value, dict):
                continue
            key = f"preparation.friction.{density}.{model}"
            for psd in value:
                if psd not in config["psds"]:
                    raise ConfigError(f"config key '{key}.{psd}': unknown PSD '{psd}' "
                                      f"(defined: {', '.join(sorted(config['psds']))})")
            for psd in sorted(used.get((density, model), set()) - set(value)):
                raise ConfigError(f"config key '{key}': no friction for PSD '{psd}' (the studies prepare "
                                  f"{model} {density} samples of it; give it one, or one number for every PSD)")


def merge_overlay(base: dict[str, Any], overlay: dict[str, Any]) -> dict[str, Any]:
    """``overlay`` laid over ``base`` as Snakemake lays several --configfile files: mappings merge key by key,
    any other value (lists included) replaces."""
    merged = copy.deepcopy(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge_overlay(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def load_config(*paths: str | Path) -> dict[str, Any]:
    """The validated configuration of one config file, or of several laid over each other in order (a study's
    config.yaml and an overlay such as config/beyond.yaml), as ``snakemake --configfile A B`` reads them."""
    if not paths:
        raise ConfigError("no config file given")
    raw: dict[str, Any] = {}
    for path in map(Path, paths):
        try:
            layer = _load_yaml(path.read_text())
        except FileNotFoundError as err:
            raise ConfigError(f"config file {path} not found") from err
        except yaml.YAMLError as err:
            raise ConfigError(f"config file {path} is not valid YAML: {err}") from err
        if layer is not None and not isinstance(layer, dict):
            raise ConfigError(f"config file {path} is not a mapping of config keys")
        raw = merge_overlay(raw, layer or {})
    return validate_config(raw)


# ---------------------------------------------------------------------------------------------- matrix


def paper_prep_friction(density: str, contact_model: str) -> float:
    """The paper's preparation friction of a density and contact law (the schema's default; section 2.5)."""
    return schema_default(f"preparation.friction.{density}.{contact_model}")


@dataclass(frozen=True)
class Sample:
    """A prepared sample: depends only on what changes the packing. ``prep_friction`` left out: the paper's."""

    contact_model: str
    psd: str
    density: str
    seed: int
    prep_friction: float | None = None

    def __post_init__(self):
        if self.prep_friction is None:
            object.__setattr__(self, "prep_friction", paper_prep_friction(self.density, self.contact_model))

    @property
    def prep_friction_tag(self) -> float | None:
        """The friction the ids carry: None for the paper's (its ids are those of before the choice)."""
        paper = paper_prep_friction(self.density, self.contact_model)
        return None if float(self.prep_friction) == float(paper) else self.prep_friction

    @property
    def sample_id(self) -> str:
        return layout.sample_id(self.contact_model, self.psd, self.density, self.seed, self.prep_friction_tag)


def sample_of(params: dict[str, Any]) -> Sample:
    """The sample of a stage's params (which carry contact_model, psd, density, seed and prep_friction)."""
    return Sample(params["contact_model"], params["psd"], params["density"], params["seed"], params["prep_friction"])


@dataclass(frozen=True)
class State:
    """A sample compressed to a target stress (and wetted at a suction, for wet states)."""

    sample: Sample
    stress_kind: str  # "dimensionless" (eq 14/15) or "absolute"
    stress_value: float  # σ* (dimensionless) or kPa
    suction_kpa: float | None = None
    bridge_law: str = layout.DEFAULT_BRIDGE_LAW  # capillary.model of a wet state

    @property
    def stress_tag(self) -> str:
        return layout.stress_tag(self.stress_kind, self.stress_value)

    @property
    def compressed_id(self) -> str:
        return layout.compressed_id(self.sample.sample_id, self.stress_tag)

    @property
    def state_id(self) -> str:
        if self.suction_kpa is None:
            return self.compressed_id
        return layout.wet_state_id(self.compressed_id, layout.suction_tag(self.suction_kpa), self.bridge_law)

    @property
    def moisture(self) -> str:
        return "dry" if self.suction_kpa is None else "wet"


@dataclass(frozen=True)
class Run:
    """One triaxial shear test."""

    state: State
    study: str  # "dry" (dimensionless-stress study) or "wet" (10 kPa study incl. dry references)

    @property
    def run_id(self) -> str:
        s = self.state
        return layout.run_id(s.sample.contact_model, s.sample.psd, s.sample.density, s.suction_kpa, s.stress_tag,
                             s.sample.seed, s.bridge_law, s.sample.prep_friction_tag)

    def describe(self) -> dict[str, Any]:
        """Flat description of the run (stored in every output file's attributes)."""
        s = self.state
        # the law only where it is not the paper's: a toroidal run's description (part of its params and
        # checkpoint key) is the one of before the choice existed
        law = {} if s.bridge_law == layout.DEFAULT_BRIDGE_LAW else {"capillary_model": s.bridge_law}
        return {
            "run_id": self.run_id, "study": self.study, **law,
            "contact_model": s.sample.contact_model, "psd": s.sample.psd, "density": s.sample.density,
            **_prep_friction_key(s.sample), "seed": s.sample.seed, "moisture": s.moisture,
            "suction_kpa": s.suction_kpa if s.suction_kpa is not None else float("nan"),
            "stress_kind": s.stress_kind, "stress_value": s.stress_value,
            "sample_id": s.sample.sample_id, "compressed_id": s.compressed_id, "state_id": s.state_id,
        }


def _prep_friction_key(sample: Sample) -> dict[str, float]:
    """A description's ``prep_friction``, only where it is not the paper's: the description of a sample of the
    paper's friction (part of its params and checkpoint keys) is the one of before the choice existed."""
    return {} if sample.prep_friction_tag is None else {"prep_friction": sample.prep_friction}


def prep_frictions(config: dict[str, Any], contact_model: str, psd: str, density: str) -> list[float]:
    """The preparation frictions of one condition: ``preparation.friction.<density>.<model>`` is one number for
    every PSD, or a mapping PSD -> a number or a list (one sample per friction), validated by validate_config."""
    value = config["preparation"]["friction"][density][contact_model]
    if isinstance(value, dict):
        if psd not in value:
            raise ConfigError(f"config key 'preparation.friction.{density}.{contact_model}': no friction for "
                              f"PSD '{psd}'")
        value = value[psd]
    return list(value) if isinstance(value, list) else [value]


def _samples(config: dict[str, Any], contact_model: str, psd: str, density: str, seed: int) -> list[Sample]:
    return [Sample(contact_model, psd, density, seed, friction)
            for friction in prep_frictions(config, contact_model, psd, density)]


def dry_seeds(config: dict[str, Any], contact_model: str) -> list[int]:
    """The seeds of one contact model's dry runs: studies.dry.model_seeds where it names the model, else seeds."""
    return list(config["studies"]["dry"].get("model_seeds", {}).get(contact_model, config["seeds"]))


def expand_runs(config: dict[str, Any]) -> list[Run]:
    """Every triaxial run the configuration asks for, in a stable order."""
    runs: list[Run] = []
    dry = config["studies"]["dry"]
    if dry["enabled"]:
        # the top-level seeds first, then those only a model's own seeds add: without studies.dry.model_seeds
        # the order (and so every run's place) is that of before the key
        seeds = list(dict.fromkeys([*config["seeds"], *(seed for model in dry["contact_models"]
                                                         for seed in dry_seeds(config, model))]))
        for seed in seeds:
            for model in dry["contact_models"]:
                if seed not in dry_seeds(config, model):
                    continue
                for psd in dry["psds"]:
                    for density in dry["densities"]:
                        for sample in _samples(config, model, psd, density, seed):
                            state = State(sample, "dimensionless", dry["dimensionless_stress"])
                            runs.append(Run(state, "dry"))
    wet = config["studies"]["wet"]
    if wet["enabled"]:
        for seed in config["seeds"]:
            for psd in wet["psds"]:
                for density in wet["densities"]:
                    for sample in _samples(config, wet["contact_model"], psd, density, seed):
                        if wet["dry_reference"]:
                            runs.append(Run(State(sample, "absolute", wet["confining_stress_kpa"]), "wet"))
                        for suction in config["suctions_kpa"]:
                            for law in bridge_laws(config, suction):
                                state = State(sample, "absolute", wet["confining_stress_kpa"], float(suction), law)
                                runs.append(Run(state, "wet"))
    ids = [r.run_id for r in runs]
    duplicates = {i for i in ids if ids.count(i) > 1}
    if duplicates:
        raise ConfigError(f"config key 'suctions_kpa': values give duplicate runs {sorted(duplicates)}")
    return runs


def bridge_laws(config: dict[str, Any], suction_kpa: float | None = None) -> list[str]:
    """The bridge laws of the wet runs (capillary.model: one name or a list; left out, the paper's); with a
    suction, those that run at it (capillary.model_suctions_kpa restricts a law to the suctions it lists)."""
    model = config["capillary"].get("model", layout.DEFAULT_BRIDGE_LAW)
    laws = [model] if isinstance(model, str) else list(model)
    if suction_kpa is None:
        return laws
    only_at = config["capillary"].get("model_suctions_kpa", {})
    return [law for law in laws if law not in only_at or any(math.isclose(float(suction_kpa), float(s))
                                                             for s in only_at[law])]


def capillary_parameters(config: dict[str, Any], law: str) -> dict[str, Any]:
    """A wet stage's capillary params: the physical constants, and the law where it is not the paper's (so
    that a toroidal stage's params, and a shear's checkpoint key, are those of before the choice existed)."""
    cap = {k: v for k, v in config["capillary"].items() if k not in ("model", "model_suctions_kpa")}
    return cap if law == layout.DEFAULT_BRIDGE_LAW else {**cap, "model": law}


def run_table(config: dict[str, Any]) -> dict[str, Run]:
    return {run.run_id: run for run in expand_runs(config)}


def retention_states(config: dict[str, Any]) -> list[State]:
    """The wetted states of the water-retention curve (studies.retention), in a stable order: each compressed
    state of the wet study at each retention suction with each law."""
    retention, wet = config["studies"]["retention"], config["studies"]["wet"]
    if not retention["enabled"]:
        return []
    states = []
    for seed in config["seeds"]:
        for psd in wet["psds"]:
            for density in wet["densities"]:
                for sample in _samples(config, wet["contact_model"], psd, density, seed):
                    for law in retention["models"]:
                        for suction in retention["suctions_kpa"]:
                            states.append(State(sample, "absolute", wet["confining_stress_kpa"], float(suction),
                                                law))
    return states


def describe_state(state: State) -> dict[str, Any]:
    """Flat description of a (wetted) state, as Run.describe for runs."""
    return {"state_id": state.state_id, "compressed_id": state.compressed_id,
            "contact_model": state.sample.contact_model, "psd": state.sample.psd, "density": state.sample.density,
            "seed": state.sample.seed, "stress_kind": state.stress_kind, "stress_value": state.stress_value,
            "suction_kpa": state.suction_kpa if state.suction_kpa is not None else float("nan"),
            "bridge_law": state.bridge_law, **_prep_friction_key(state.sample)}


def state_table(config: dict[str, Any]) -> dict[str, State]:
    """Every state a stage makes: those the runs shear from and the retention curve's wetted states."""
    table = {run.state.state_id: run.state for run in expand_runs(config)}
    for state in retention_states(config):
        table.setdefault(state.state_id, state)
    return table


def compressed_table(config: dict[str, Any]) -> dict[str, State]:
    """Dry compressed states by id (wet states start from these)."""
    table: dict[str, State] = {}
    for s in [run.state for run in expand_runs(config)] + retention_states(config):
        table[s.compressed_id] = State(s.sample, s.stress_kind, s.stress_value)
    return table


def sample_table(config: dict[str, Any]) -> dict[str, Sample]:
    states = [run.state for run in expand_runs(config)] + retention_states(config)
    return {state.sample.sample_id: state.sample for state in states}


# Keys that only stop a stage gone wrong (a step cap, the hard time limit of one LIGGGHTS process), each with
# the value every checkpoint key and every saved state's parameters were made under until the key stopped
# depending on it (the prep cap 2026-12-18, the others 2026-12-22: each at its default, never changed until
# then). A stage that ends within its limits computes the same under any value, so the checkpoint keys (a
# preparation pass's, a shear's) and restore's check of a saved state hold each at this value: raising one
# re-keys nothing, and a stage it stopped resumes from its checkpoint.
STAGE_CAPS = {("numerics", "prep", "max_steps"): 2_000_000, ("numerics", "timeout_s"): 36000,
              ("numerics", "compress", "max_steps"): 3_000_000, ("numerics", "wet", "max_steps"): 3_000_000}


def _with_caps(params: dict[str, Any], value_of) -> dict[str, Any]:
    """A copy of ``params`` with each ``STAGE_CAPS`` key it holds set to ``value_of(path)``."""
    held = copy.deepcopy(params)
    for path in STAGE_CAPS:
        node = held
        for part in path[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and path[-1] in node:
            node[path[-1]] = value_of(path)
    return held


def with_caps_held(params: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``params`` with each ``STAGE_CAPS`` key it holds set to its held value (what checkpoint keys
    and saved-state checks compare)."""
    return _with_caps(params, STAGE_CAPS.__getitem__)


def workflow_params(params: dict[str, Any]) -> dict[str, Any]:
    """A stage's params as its rule hands them to Snakemake: each ``STAGE_CAPS`` key at its schema default.
    Snakemake re-runs a job whose recorded params changed (``rerun-triggers: params``), and a finished job
    whose cap was raised in the config (a stage stopped by it elsewhere) must not run again; the stage gets
    the config's value back from :func:`with_config_caps`. The default, not the held value: it is what
    the params of every job run so far under the default config recorded."""
    return _with_caps(params, lambda path: schema_default(".".join(path)))


def with_config_caps(params: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    """``params`` (a rule's, :func:`workflow_params`) with each ``STAGE_CAPS`` key at its value in
    ``config`` (the workflow's, validated here: defaults filled in): what the stage runs under."""
    config = validate_config(config)

    def value_of(path):
        node = config
        for part in path:
            node = node[part]
        return node
    return _with_caps(params, value_of)


# The numerics sub-sections each stage reads. Workflow params carry only these, so that tuning, e.g., the
# shear servo does not make Snakemake re-run (and first delete) finished preparations and compressions.
STAGE_NUMERICS = {"prepare": ("prep",), "compress": ("compress",), "wet": ("compress", "wet"),
                  "shear": ("shear",)}
_STAGE_SECTIONS = ("prep", "compress", "wet", "shear")


def for_stage(params: dict[str, Any], stage: str) -> dict[str, Any]:
    """``params`` with its ``numerics`` reduced to the shared keys and the sections ``stage`` reads."""
    if stage not in STAGE_NUMERICS:
        raise ConfigError(f"unknown stage '{stage}' (one of {sorted(STAGE_NUMERICS)})")
    keep = STAGE_NUMERICS[stage]
    numerics = {k: v for k, v in params["numerics"].items() if k not in _STAGE_SECTIONS or k in keep}
    return {**params, "numerics": numerics}


def sample_parameters(config: dict[str, Any], sample: Sample) -> dict[str, Any]:
    """Everything that determines a prepared sample (and nothing else, so unrelated edits don't rerun it)."""
    psd = config["psds"][sample.psd]
    if not any(float(f) == float(sample.prep_friction)
               for f in prep_frictions(config, sample.contact_model, sample.psd, sample.density)):
        raise ConfigError(f"config key 'preparation.friction.{sample.density}.{sample.contact_model}': gives the "
                          f"{sample.psd} samples no friction {sample.prep_friction} (sample {sample.sample_id})")
    return {
        # the keys and their order of before the friction choice (Snakemake compares the params' repr)
        "contact_model": sample.contact_model, "psd": sample.psd, "density": sample.density, "seed": sample.seed,
        "psd_min_ratio": psd["min_ratio"], "psd_max_ratio": psd["max_ratio"],
        "prep_friction": sample.prep_friction,
        "material": config["material"],
        "contact": config["contact_models"][sample.contact_model],
        "rve_edge_diameters": config["rve"]["edge_diameters"],
        "numerics": config["numerics"],
    }


def prepare_parameters(config: dict[str, Any], sample: Sample) -> dict[str, Any]:
    """The prepare_sample rule's params."""
    return for_stage(sample_parameters(config, sample), "prepare")


def compress_parameters(config: dict[str, Any], state: State) -> dict[str, Any]:
    """The compress_sample rule's params (``state``: a dry compressed state)."""
    return for_stage({
        **sample_parameters(config, state.sample),
        "stress_kind": state.stress_kind,
        "stress_value": state.stress_value,
    }, "compress")


def wet_parameters(config: dict[str, Any], state: State) -> dict[str, Any]:
    """The wet_sample rule's params (``state``: a wetted state)."""
    return for_stage({
        **sample_parameters(config, state.sample),
        "stress_kind": state.stress_kind,
        "stress_value": state.stress_value,
        "suction_kpa": state.suction_kpa,
        "capillary": capillary_parameters(config, state.bridge_law),
    }, "wet")


def run_description(config: dict[str, Any], run: Run) -> dict[str, Any]:
    """Run metadata for the netCDF attributes (the convert_run rule's params): the run's own full
    configuration, nothing of other runs (so adding a suction does not re-run the conversion of existing runs),
    its limits at their defaults (:func:`workflow_params`: a raised limit changes nothing computed)."""
    return {**run.describe(),
            "config": json.dumps(workflow_params(shear_parameters(config, run)), sort_keys=True, default=str)}


# numerics.shear keys that only one contact law reads. A run carries only its own law's keys: its params,
# and so its checkpoint key (which hashes them), do not change when the other law's shear numerics do.
MODEL_SHEAR_KEYS = {"hertz": ("hertz_dt", "dt_overlap_growth", "dt_safety", "dt_max_fraction_rayleigh"),
                    "hooke": ("hooke_dt_factor",)}


def shear_parameters(config: dict[str, Any], run: Run) -> dict[str, Any]:
    """Everything the shear of ``run`` reads (the shear rule's params; benchmarks use the same)."""
    state = run.state
    params = {**sample_parameters(config, state.sample), "run": run.describe(),
              "stress_kind": state.stress_kind, "stress_value": state.stress_value, "shear": config["shear"]}
    if state.suction_kpa is not None:
        params.update(suction_kpa=state.suction_kpa, capillary=capillary_parameters(config, state.bridge_law))
    params = for_stage(params, "shear")
    other = {key for model, keys in MODEL_SHEAR_KEYS.items() if model != state.sample.contact_model for key in keys}
    shear_numerics = {k: v for k, v in params["numerics"]["shear"].items() if k not in other}
    return {**params, "numerics": {**params["numerics"], "shear": shear_numerics}}


def shear_start_restart(results_dir: str | Path, run: Run) -> Path:
    """The restart file a run shears from: its compressed state, or the wetted version of it."""
    state = run.state
    if state.suction_kpa is None:
        return Path(layout.compressed_restart(results_dir, state.compressed_id))
    return Path(layout.wetted_restart(results_dir, state.state_id))
