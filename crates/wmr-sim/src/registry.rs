//! The registry of controller kinds: what `kind = "…"` may name in a scenario's
//! `[[controller]]` entries.
//!
//! [`Registry::builtin`] holds the seed study's kinds (`kinematic_pd`, `computed_torque`, `nn`)
//! and `open_loop`, whose parameters are the entry's own keys (`kinematic`, `gains`, `network`,
//! `path`; `docs/scenarios.md`), and the library's trackers of [`crate::kinds`]
//! (`computed_torque_pi`, …, `mpc`), registered kinds like a user's, with
//! `[controller.params]`. A user's crate adds its own kind with
//! [`Registry::register`]: a [`ControllerKind`] names the kind, deserialises its parameter
//! table `[controller.params]` into a typed struct (with `validate()`,
//! [`wmr_core::params::Validate`]) and builds the controller from it. A scenario loaded with
//! that registry ([`crate::scenario::load_with`]) may then name the kind; every tool that runs
//! scenarios — `run`, `compare` and its report, `sweep`, `tune`, `bench` — runs it like a
//! built-in one, because the loaded scenario carries its registry to wherever controllers are
//! built. Problems in the parameters are reported like any other key: file, line, full key
//! path (`controller[2].params.horizon`), value and expectation.
//!
//! ```
//! use serde::{Deserialize, Serialize};
//! use wmr_core::control::{Command, ControlInput, Controller};
//! use wmr_core::params::{Validate, Violation};
//! use wmr_sim::registry::{BuildContext, ControllerKind, Registry};
//!
//! /// Holds constant wheel torques (a toy).
//! #[derive(Clone, Debug)]
//! struct Constant(wmr_core::nalgebra::Vector2<f64>);
//! impl Controller for Constant {
//!     fn step(&mut self, _: &ControlInput) -> Command {
//!         Command::Torque(self.0)
//!     }
//!     fn reset(&mut self) {}
//! }
//!
//! /// `[controller.params]` of `kind = "constant"`.
//! #[derive(Clone, Debug, Default, Serialize, Deserialize)]
//! #[serde(deny_unknown_fields, default)]
//! struct ConstantParams {
//!     /// Torque on each wheel, N·m.
//!     torque: f64,
//! }
//! impl Validate for ConstantParams {
//!     fn validate(&self, report: &mut dyn FnMut(Violation)) {
//!         wmr_core::params::check_finite("torque", self.torque, report);
//!     }
//! }
//!
//! struct ConstantKind;
//! impl ControllerKind for ConstantKind {
//!     type Params = ConstantParams;
//!     type Controller = Constant;
//!     fn kind(&self) -> &'static str {
//!         "constant"
//!     }
//!     fn description(&self) -> &'static str {
//!         "constant wheel torques"
//!     }
//!     fn build(&self, p: &ConstantParams, _: &BuildContext<'_>) -> Result<Constant, String> {
//!         Ok(Constant(wmr_core::nalgebra::Vector2::new(p.torque, p.torque)))
//!     }
//! }
//!
//! let mut registry = Registry::builtin();
//! registry.register(ConstantKind).unwrap();
//! let text = "name = \"demo\"\n[[controller]]\nkind = \"constant\"\n[controller.params]\ntorque = \"a lot\"\n";
//! let err = wmr_sim::scenario::parse_with(text, "demo.toml", ".".into(), &registry).unwrap_err();
//! assert!(err.to_string().starts_with("demo.toml:5:1: key `controller[0].params.torque`"), "{err}");
//! ```

use crate::error::InputIssue;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use wmr_core::actuator::DcMotor;
use wmr_core::control::Controller;
use wmr_core::params::{RobotParams, Validate, Violation};

/// What a controller kind may use to build its controller: the nominal model, the run's
/// timing and seed, and the scenario's folder (for files its parameters name).
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub struct BuildContext<'a> {
    /// What the controllers believe the robot is (`[robot]` overridden by `[model]`).
    pub model: &'a RobotParams,
    /// Nominal DC motors, when the plant has motors.
    pub model_motors: Option<&'a DcMotor>,
    /// Control period `T_c`, s.
    pub control_period: f64,
    /// The run's seed (`simulation.seed`), for controllers with random elements.
    pub seed: u64,
    /// Folder that relative paths in the scenario are resolved against.
    pub base_dir: &'a Path,
}

impl BuildContext<'_> {
    /// Resolves a path written in the scenario relative to the scenario's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }
}

/// A controller kind that scenario files can name. Implement it for a marker type and
/// [`register`](Registry::register) it (see the [module docs](self)).
pub trait ControllerKind: Send + Sync + 'static {
    /// The entry's `[controller.params]`: deserialised with serde (use
    /// `#[serde(deny_unknown_fields, default)]` so a typo is an error and absent keys take
    /// their defaults), then checked with [`Validate::validate`].
    type Params: DeserializeOwned + Serialize + Default + Validate + Clone + fmt::Debug + Send + Sync + 'static;
    /// The controller it builds; cloned once per run.
    type Controller: Controller + Clone + fmt::Debug + Send + Sync + 'static;
    /// The name written as `kind = "…"`: `[a-z0-9_]`, not a built-in kind.
    fn kind(&self) -> &'static str;
    /// One line for listings (`wmr controller list`) and docs.
    fn description(&self) -> &'static str;
    /// Builds the controller from validated parameters; an `Err` is reported as a problem of
    /// the entry's `params` (say what was expected).
    fn build(&self, params: &Self::Params, ctx: &BuildContext<'_>) -> Result<Self::Controller, String>;
    /// `K_y` (1/m²) of the controller's kinematic law, if it has one: the logged Lyapunov
    /// function `V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y` is then that of the controller's own
    /// design. `None` (the default): the V₁ and V₂ columns are NaN.
    fn lyapunov_ky(&self, params: &Self::Params) -> Option<f64> {
        let _ = params;
        None
    }
}

/// A built controller of any registered kind: a [`Controller`] that can be cloned behind a box
/// and sent to the threads of a sweep.
pub trait DynController: Controller + fmt::Debug + Send + Sync {
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn DynController>;
}

impl<T: Controller + Clone + fmt::Debug + Send + Sync + 'static> DynController for T {
    fn clone_box(&self) -> Box<dyn DynController> {
        Box::new(self.clone())
    }
}

impl Clone for Box<dyn DynController> {
    fn clone(&self) -> Self {
        (**self).clone_box()
    }
}

/// The object-safe face of a [`ControllerKind`].
trait ErasedKind: Send + Sync {
    fn description(&self) -> &'static str;
    fn check(&self, params: &toml::Table, prefix: &str, values: bool) -> Vec<InputIssue>;
    fn default_params(&self) -> Result<toml::Table, String>;
    fn build(&self, params: &toml::Table, ctx: &BuildContext<'_>) -> Result<Box<dyn DynController>, String>;
    fn lyapunov_ky(&self, params: &toml::Table) -> Option<f64>;
}

struct Typed<K>(K);

impl<K: ControllerKind> Typed<K> {
    fn params(params: &toml::Table) -> Result<K::Params, Vec<InputIssue>> {
        use serde::Deserialize as _;
        match K::Params::deserialize(toml::Value::Table(params.clone())) {
            Ok(p) => Ok(p),
            Err(e) => {
                // The value deserializer does not say where: re-read the table as a document,
                // whose deserializer names the key path (and the expectation) of the problem.
                // The kind's parameters are its own schema: no table of words describes them.
                let text = toml::to_string(params).unwrap_or_default();
                let located = crate::diag::Document::parse(&text)
                    .ok()
                    .and_then(|doc| doc.deserialize::<K::Params>(|_| None).err())
                    .filter(|issues| !issues.is_empty());
                Err(located.unwrap_or_else(|| {
                    vec![InputIssue { key: String::new(), value: None, expected: e.message().trim().to_string(), line: None }]
                }))
            }
        }
    }
}

impl<K: ControllerKind> ErasedKind for Typed<K> {
    fn description(&self) -> &'static str {
        self.0.description()
    }
    fn check(&self, params: &toml::Table, prefix: &str, values: bool) -> Vec<InputIssue> {
        let full = |key: &str| if key.is_empty() { prefix.to_string() } else { format!("{prefix}.{key}") };
        let p = match Self::params(params) {
            Ok(p) => p,
            Err(issues) => {
                return issues
                    .into_iter()
                    .map(|mut i| {
                        i.key = full(&i.key);
                        i.line = None;
                        i
                    })
                    .collect()
            }
        };
        let mut issues = Vec::new();
        if values {
            p.validate(&mut |v: Violation| issues.push(InputIssue::new(full(v.key), v.value, v.expected)));
        }
        issues
    }
    fn default_params(&self) -> Result<toml::Table, String> {
        toml::Table::try_from(K::Params::default()).map_err(|e| e.to_string())
    }
    fn build(&self, params: &toml::Table, ctx: &BuildContext<'_>) -> Result<Box<dyn DynController>, String> {
        let p = Self::params(params).map_err(|i| i.first().map_or_else(String::new, |i| i.expected.clone()))?;
        Ok(Box::new(self.0.build(&p, ctx)?))
    }
    fn lyapunov_ky(&self, params: &toml::Table) -> Option<f64> {
        Self::params(params).ok().and_then(|p| self.0.lyapunov_ky(&p))
    }
}

/// The built-in kinds and what each is (their parameters are the entry's own keys).
pub const BUILTIN_KINDS: [(&str, &str); 4] = [
    ("kinematic_pd", "(a) Kanayama kinematic law + PD wheel-speed loops (seed Fig. 2)"),
    ("computed_torque", "(b) backstepping computed torque with the nominal model (seed Fig. 3)"),
    ("nn", "(c) two-layer NN inverse model with Fierro-Lewis tuning laws (seed Fig. 6)"),
    ("open_loop", "playback of logged torques or voltages from a CSV"),
];

/// Why a kind could not be registered.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RegistryError {
    /// The name is a built-in kind's or was registered already.
    #[error("controller kind `{0}` is already registered")]
    Duplicate(String),
    /// The name is not `[a-z0-9_]+`.
    #[error("controller kind `{0}`: expected a name of lower-case letters, digits and `_`")]
    BadName(String),
    /// The kind's default parameters cannot be written as a TOML table.
    #[error("controller kind `{kind}`: its default parameters cannot be written as a TOML table ({message})")]
    Params {
        /// The kind.
        kind: String,
        /// The serializer's message.
        message: String,
    },
}

/// The controller kinds a scenario may name. Cheap to clone (shared); a loaded scenario keeps
/// the registry it was parsed with.
#[derive(Clone)]
pub struct Registry {
    custom: Arc<BTreeMap<&'static str, Arc<dyn ErasedKind>>>,
    /// Registered kinds in the order they were registered.
    order: Arc<Vec<&'static str>>,
    /// How many of them are the library's ([`Registry::builtin`]): they list first, in order.
    library: usize,
}

impl Default for Registry {
    /// [`Registry::builtin`].
    fn default() -> Self {
        Self::builtin()
    }
}

impl Registry {
    /// No registered kind: only the seed's built-in kinds ([`BUILTIN_KINDS`]).
    /// [`Registry::builtin`] (in `crate::kinds`) adds the library's trackers to it.
    pub(crate) fn seed_only() -> Self {
        Registry { custom: Arc::default(), order: Arc::default(), library: 0 }
    }

    /// Marks every kind registered so far as the library's (they list first, in order).
    pub(crate) fn seal_library(&mut self) {
        self.library = self.order.len();
    }

    /// Adds a kind. Refused when its name is taken (a built-in kind or one registered before)
    /// or is not `[a-z0-9_]+`, or when its default parameters are not a TOML table.
    pub fn register<K: ControllerKind>(&mut self, kind: K) -> Result<&mut Self, RegistryError> {
        let name = kind.kind();
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_') {
            return Err(RegistryError::BadName(name.to_string()));
        }
        if self.contains(name) {
            return Err(RegistryError::Duplicate(name.to_string()));
        }
        let erased = Typed(kind);
        erased.default_params().map_err(|message| RegistryError::Params { kind: name.to_string(), message })?;
        Arc::make_mut(&mut self.custom).insert(name, Arc::new(erased));
        Arc::make_mut(&mut self.order).push(name);
        Ok(self)
    }

    /// Whether `kind` is a built-in or registered kind.
    pub fn contains(&self, kind: &str) -> bool {
        BUILTIN_KINDS.iter().any(|(k, _)| *k == kind) || self.custom.contains_key(kind)
    }

    /// Every kind with its description: the seed's built-in ones first, then the library's
    /// trackers in the order they were registered (`crate::kinds::LIBRARY_KINDS`), then any
    /// other registered kind by name.
    pub fn kinds(&self) -> Vec<(&'static str, &'static str)> {
        let (library, others) = self.order.split_at(self.library);
        let mut others = others.to_vec();
        others.sort_unstable();
        let described = |k: &&'static str| (*k, self.custom[k].description());
        BUILTIN_KINDS.iter().copied().chain(library.iter().map(described)).chain(others.iter().map(described)).collect()
    }

    /// The problems of a registered kind's entry `prefix` (`controller[2]`): an unknown kind
    /// (with the kinds it could be), parameters that do not deserialise, and (if `values`)
    /// every violation of their `validate()`; keys are full paths (`controller[2].params.x`).
    pub(crate) fn check(&self, kind: &str, params: &toml::Table, prefix: &str, values: bool) -> Vec<InputIssue> {
        match self.custom.get(kind) {
            Some(k) => k.check(params, &format!("{prefix}.params"), values),
            None => vec![self.unknown_kind(kind, &format!("{prefix}.kind"))],
        }
    }

    /// The issue of a `kind` that is not registered: the list of kinds and the nearest one.
    pub(crate) fn unknown_kind(&self, kind: &str, key: &str) -> InputIssue {
        let names: Vec<&str> = self.kinds().iter().map(|(k, _)| *k).collect();
        InputIssue::new(key, format!("\"{}\"", crate::diag::printable(kind)), crate::diag::one_of(kind, &names))
    }

    /// Builds the controller of a registered kind's entry (whose parameters were checked).
    pub(crate) fn build(&self, kind: &str, params: &toml::Table, ctx: &BuildContext<'_>) -> Result<Box<dyn DynController>, String> {
        match self.custom.get(kind) {
            Some(k) => k.build(params, ctx),
            None => Err(format!("a registered controller kind (\"{kind}\" is not one)")),
        }
    }

    /// `K_y` of a registered kind's entry, for the logged V₁.
    pub(crate) fn lyapunov_ky(&self, kind: &str, params: &toml::Table) -> Option<f64> {
        self.custom.get(kind).and_then(|k| k.lyapunov_ky(params))
    }

    /// The default parameter table of a registered kind (what `wmr scenario show` writes when
    /// an entry leaves keys out).
    pub fn default_params(&self, kind: &str) -> Option<toml::Table> {
        self.custom.get(kind).and_then(|k| k.default_params().ok())
    }
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.kinds().iter().map(|(k, _)| k)).finish()
    }
}

/// Registries are equal when they know the same kind names.
impl PartialEq for Registry {
    fn eq(&self, other: &Self) -> bool {
        self.custom.keys().eq(other.custom.keys())
    }
}
