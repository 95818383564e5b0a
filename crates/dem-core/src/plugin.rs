//! Registration of plugins in one place: the [`plugin!`](crate::plugin!) macro.
//!
//! A plugin (contact law, wall, bond model, stage condition or action) has three faces that
//! must agree: the `typetag` name by which a scenario selects its configuration type, the
//! descriptor that `dem models` lists (name, summary, parameters with units and defaults),
//! and, for laws and walls, the name its runtime object reports. `plugin!` takes the name,
//! the summary and the parameter docs once and emits
//!
//! * `$vis const $DESCRIPTOR`: the [`LawDescriptor`](crate::law::LawDescriptor) (contact
//!   laws, walls, bond models) or [`StageDescriptor`](crate::stage::StageDescriptor) (stage
//!   conditions and actions) with that name, of the kind given by the trait;
//! * its `inventory` registration (what [`crate::law::registered`] and
//!   [`crate::stage::registered`] list);
//! * the `#[typetag::serde(name = ...)]` implementation of the trait, around the methods you
//!   write (the plugin crate needs no `typetag` dependency).
//!
//! The trait named after `impl` selects the kind; it is one of `ContactLawConfig` (tagged
//! `type = "NAME"`), `WallConfig` (`type = "NAME"`), `BondConfig` (`type = "NAME"`),
//! `StageConditionConfig` (`NAME = { ... }`) and `StageAction` (`NAME = { ... }` or
//! `NAME = "value"`), written as a bare name (the macro supplies the path). Use the
//! descriptor's name for the runtime name, so that all three stay equal:
//! `fn name(&self) -> &str { DESCRIPTOR.name }`. The guide is `docs/plugins.md`.
//!
//! ```
//! use dem_core::law::{ContactModel, ParamDoc};
//! use dem_core::Material;
//! use serde::{Deserialize, Serialize};
//!
//! /// Scenario configuration of `type = "doc_spring"`.
//! #[derive(Clone, Debug, Serialize, Deserialize)]
//! #[serde(deny_unknown_fields)]
//! pub struct DocSpringConfig {
//!     /// Normal stiffness (N/m), > 0.
//!     pub kn: f64,
//!     /// Friction coefficient (-), ≥ 0.
//!     #[serde(default)]
//!     pub friction: f64,
//! }
//!
//! dem_core::plugin! {
//!     /// Descriptor of `doc_spring`.
//!     pub const DESCRIPTOR = "doc_spring";
//!     summary = "A linear spring, for the documentation";
//!     params = &[
//!         ParamDoc::required("kn", "N/m", "1e5", "normal stiffness, > 0"),
//!         ParamDoc::optional("friction", "-", "0", "friction coefficient, ≥ 0"),
//!     ];
//!     impl ContactLawConfig for DocSpringConfig {
//!         fn validate(&self) -> anyhow::Result<()> {
//!             if !(self.kn > 0.0 && self.kn.is_finite()) {
//!                 anyhow::bail!("`kn` = {} N/m; allowed: a finite value > 0", self.kn);
//!             }
//!             Ok(())
//!         }
//!         fn build(&self, _a: &Material, _b: &Material) -> anyhow::Result<Box<dyn ContactModel>> {
//!             anyhow::bail!("not needed in this example")
//!         }
//!     }
//! }
//!
//! assert_eq!(DESCRIPTOR.kind, "contact law");
//! assert!(dem_core::law::registered().iter().any(|d| d.name == "doc_spring"));
//! ```

/// Registers a plugin: its descriptor (name, summary, parameter docs) and its `typetag`
/// implementation under the same name (see the [module docs](mod@crate::plugin) for what it emits
/// and an example).
///
/// ```text
/// dem_core::plugin! {
///     /// Descriptor of `NAME`.
///     pub const DESCRIPTOR = "NAME";
///     summary = "what it does, with its reference and sign conventions";
///     params = &[ParamDoc::required("key", "unit", "example", "meaning and range"), ...];
///     impl ContactLawConfig for MyConfig {   // or WallConfig, BondConfig,
///         fn validate(&self) -> ... { ... }  // StageConditionConfig, StageAction
///         fn build(&self, ...) -> ... { ... }
///     }
/// }
/// ```
#[macro_export]
macro_rules! plugin {
    (
        $(#[$meta:meta])*
        $vis:vis const $desc:ident = $name:literal;
        summary = $summary:expr;
        params = $params:expr;
        impl $trait_:ident for $ty:ty { $($body:tt)* }
    ) => {
        $crate::__plugin_impl! {
            @$trait_ [$(#[$meta])*] [$vis] $desc, $name, $summary, $params, $ty, { $($body)* }
        }
    };
}

/// The kind-specific half of [`plugin!`]: descriptor type, kind string and trait path.
#[doc(hidden)]
#[macro_export]
macro_rules! __plugin_impl {
    (@ContactLawConfig $($rest:tt)*) => {
        $crate::__plugin_emit! { law::LawDescriptor, "contact law", law::ContactLawConfig, $($rest)* }
    };
    (@WallConfig $($rest:tt)*) => {
        $crate::__plugin_emit! { law::LawDescriptor, "wall", wall::WallConfig, $($rest)* }
    };
    (@BondConfig $($rest:tt)*) => {
        $crate::__plugin_emit! { law::LawDescriptor, "bond model", bond::BondConfig, $($rest)* }
    };
    (@StageConditionConfig $($rest:tt)*) => {
        $crate::__plugin_emit! { stage::StageDescriptor, "stage condition", stage::StageConditionConfig, $($rest)* }
    };
    (@StageAction $($rest:tt)*) => {
        $crate::__plugin_emit! { stage::StageDescriptor, "stage action", stage::StageAction, $($rest)* }
    };
    (@$other:ident $($rest:tt)*) => {
        ::core::compile_error!(::core::concat!(
            "dem_core::plugin!: `impl ",
            ::core::stringify!($other),
            " for ...` is not a plugin trait; allowed: ContactLawConfig, WallConfig, BondConfig, ",
            "StageConditionConfig, StageAction"
        ));
    };
}

/// Emits the descriptor, its registration and the `typetag` implementation for [`plugin!`].
#[doc(hidden)]
#[macro_export]
macro_rules! __plugin_emit {
    (
        $dmod:ident :: $dty:ident, $kind:literal, $tmod:ident :: $trait_:ident,
        [$(#[$meta:meta])*] [$vis:vis] $desc:ident, $name:literal, $summary:expr, $params:expr, $ty:ty,
        { $($body:tt)* }
    ) => {
        $(#[$meta])*
        $vis const $desc: $crate::$dmod::$dty = $crate::$dmod::$dty {
            kind: $kind,
            name: $name,
            summary: $summary,
            params: $params,
        };
        $crate::__private::inventory::submit! { $desc }
        const _: () = {
            // `typetag`'s expansion names the crate `typetag`: the re-export serves it, so a
            // plugin crate needs no dependency of its own
            use $crate::__private::typetag;
            #[typetag::serde(name = $name)]
            impl $crate::$tmod::$trait_ for $ty {
                $($body)*
            }
        };
    };
}
