//! The one config path: an environment's arguments as a user writes them (`gymnasium.make`'s
//! kwargs), merged onto a preset and parsed once; every error names its dotted field.

use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_json::{Map, Value};

use crate::config::EnvConfig;
use crate::error::{Error, Result};
use crate::observed::{ObsSpec, ObservedEnv};
use crate::perception::PerceptionConfig;
use crate::task::ResetOptions;

/// An environment's arguments. `config` overrides any section of the preset's config, then
/// `cloth`, `randomize` and `max_steps` override theirs.
///
/// ```
/// use halffold_env::EnvArgs;
/// let env = EnvArgs::from_json(r#"{"cloth": {"elastic": 80}, "max_steps": 12}"#).unwrap().build().unwrap();
/// assert_eq!(env.task().config().cloth.elastic, 80.0);
/// let err = EnvArgs::from_json(r#"{"cloth": {"elastik": 80}}"#).unwrap().config().unwrap_err();
/// assert!(err.to_string().contains("cloth.elastik"), "{err}");
/// ```
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvArgs {
    /// `"default"` or `"reference"`.
    pub preset: String,
    /// Overrides of any config section (`{"sim": {"substeps": 20}}`).
    pub config: Option<Value>,
    /// Overrides of the cloth section.
    pub cloth: Option<Value>,
    /// Draw `elastic` and `bending` per reset (`randomize.enabled`).
    pub randomize: bool,
    /// The step limit (`task.max_steps`).
    pub max_steps: Option<usize>,
    /// The observation mode (see [`crate::OBS_MODES`]).
    pub obs_mode: String,
    /// Overrides of the perception defaults (camera modes only).
    pub perception: Option<Value>,
}

impl Default for EnvArgs {
    fn default() -> Self {
        Self {
            preset: "default".into(),
            config: None,
            cloth: None,
            randomize: false,
            max_steps: None,
            obs_mode: "particles".into(),
            perception: None,
        }
    }
}

impl EnvArgs {
    /// Parses the arguments (a JSON object); a wrong type names the argument.
    pub fn from_json(json: &str) -> Result<Self> {
        parse(serde_json::from_str(json).map_err(|e| Error::Parse { what: "arguments", message: e.to_string() })?, "")
    }

    /// The full config: the preset, then each override in turn.
    pub fn config(&self) -> Result<EnvConfig> {
        let mut merged = serde_json::to_value(EnvConfig::preset(&self.preset)?).expect("configs serialise");
        if let Some(config) = &self.config {
            merge(&mut merged, object(config, "config")?, "")?;
        }
        if let Some(cloth) = &self.cloth {
            merge(&mut merged["cloth"], object(cloth, "cloth")?, "cloth")?;
        }
        if self.randomize {
            merged["randomize"]["enabled"] = Value::Bool(true);
        }
        if let Some(max_steps) = self.max_steps {
            merged["task"]["max_steps"] = max_steps.into();
        }
        parse(merged, "")
    }

    /// The observation spec: `obs_mode` with the perception defaults merged with `perception`.
    pub fn obs_spec(&self) -> Result<ObsSpec> {
        let perception = match &self.perception {
            None => None,
            Some(overrides) => {
                let mut merged = serde_json::to_value(PerceptionConfig::default()).expect("configs serialise");
                merge(&mut merged, object(overrides, "perception")?, "perception")?;
                Some(parse(merged, "perception.")?)
            }
        };
        ObsSpec::new(&self.obs_mode, perception)
    }

    /// The environment, reset with seed 0 (validated once, by [`crate::HalfFold::new`]).
    pub fn build(&self) -> Result<ObservedEnv> {
        let spec = self.obs_spec()?;
        ObservedEnv::new(self.config()?, spec)
    }
}

/// The cloth fields a reset cannot change: they fix the observation's shape or the start layout.
pub const GEOMETRY_FIELDS: [&str; 7] =
    ["width", "height", "resolution", "polygon", "thickness", "self_collision", "prefold_x"];

/// Parses `reset(options=...)` (JSON; `{"cloth": {...}, "pose": {...}}`), naming fields as
/// `options.cloth.elastic`.
pub fn reset_options_from_json(json: &str) -> Result<ResetOptions> {
    let value: Value =
        serde_json::from_str(json).map_err(|e| Error::Parse { what: "reset options", message: e.to_string() })?;
    if let Some(cloth) = value.get("cloth").and_then(Value::as_object) {
        if let Some(field) = GEOMETRY_FIELDS.iter().find(|f| cloth.contains_key(**f)) {
            return Err(Error::config(
                format!("options.cloth.{field}"),
                "cannot change at reset: the cloth's geometry fixes the observation space. \
                 Pass cloth={...} to gymnasium.make() instead",
            ));
        }
    }
    if !value.is_object() {
        return Err(Error::config("options", format!("must be a dict with 'cloth' and/or 'pose', got {value}")));
    }
    parse(value, "options.")
}

/// `value` as an object, or a config error naming `field`.
fn object<'a>(value: &'a Value, field: &str) -> Result<&'a Map<String, Value>> {
    value.as_object().ok_or_else(|| Error::config(field, format!("must be a dict, got {value}")))
}

/// Merges `overrides` into the full config `base` key by key (objects recurse, anything else
/// replaces); a key `base` does not have is an error naming its dotted path.
fn merge(base: &mut Value, overrides: &Map<String, Value>, path: &str) -> Result<()> {
    for (key, value) in overrides {
        let field = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
        let Some(slot) = base.get_mut(key) else {
            let known: Vec<&String> = base.as_object().map(|m| m.keys().collect()).unwrap_or_default();
            return Err(Error::config(field, format!("is not a setting: expected one of {known:?}")));
        };
        match value {
            Value::Object(o) if slot.is_object() => merge(slot, o, &field)?,
            _ => *slot = value.clone(),
        }
    }
    Ok(())
}

/// Deserialises `value`, naming the failing field's dotted path (after `prefix`).
fn parse<T: DeserializeOwned>(value: Value, prefix: &str) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { prefix.trim_end_matches('.').to_string() } else { format!("{prefix}{path}") };
        let inner = e.into_inner().to_string();
        // Python sends non-finite floats as strings (JSON has no NaN): say so plainly.
        let reason = if ["\"NaN\"", "\"Infinity\"", "\"-Infinity\""].iter().any(|s| inner.contains(s)) {
            "must be a finite number".to_string()
        } else {
            inner
        };
        let field = if field.is_empty() { "arguments".to_string() } else { field };
        Error::config(field, reason)
    })
}
