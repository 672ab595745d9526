//! What a method *is*: a Butcher tableau (and, where the lecture defines it that way, a Shu–Osher
//! form) plus metadata. No numerics here beyond validation; the analysis lives in
//! [`crate::analysis`] and the stepping in the integrators.

/// The metadata every kind of scheme carries (fields `id`, `name`, `description`, `citation`,
/// `nominal_order`), with one set of builders and accessors for [`Scheme`] and
/// [`SplittingScheme`].
macro_rules! scheme_metadata {
    () => {
        /// Set the citation (author, year, title).
        pub fn with_citation(mut self, citation: impl Into<String>) -> Self {
            self.citation = citation.into();
            self
        }

        /// Set the order the literature claims (the analysis checks it rather than trusting it).
        pub fn with_nominal_order(mut self, order: u32) -> Self {
            self.nominal_order = Some(order);
            self
        }

        /// The id users type (`tvd-rk3`, `modified-euler:alpha=0.6`, `verlet`, or a tableau
        /// file's name).
        pub fn id(&self) -> &str {
            &self.id
        }

        /// The display name.
        pub fn name(&self) -> &str {
            &self.name
        }

        /// A one-line description, from the lecture where it has one.
        pub fn description(&self) -> &str {
            &self.description
        }

        /// Where the method comes from.
        pub fn citation(&self) -> &str {
            &self.citation
        }

        /// The order of accuracy the literature claims, if known.
        pub fn nominal_order(&self) -> Option<u32> {
            self.nominal_order
        }
    };
}
pub(crate) use scheme_metadata;

mod catalogue;
pub mod exact;
mod file;
mod shu_osher;
pub mod splitting;
mod tableau;

pub use catalogue::{
    PublishedDigits, SchemeId, backward_euler, bogacki_shampine, by_spec, catalogue,
    dormand_prince, forward_euler, heun, heun_euler, implicit_midpoint, known_ids, midpoint,
    modified_euler, modified_euler_exact, published_digits, rk3, rk4, sdirk2, tr_bdf2, trapezoid,
    tsitouras5, tvd_rk3,
};
pub use file::{from_toml_file, from_toml_str};
pub use shu_osher::ShuOsher;
pub use splitting::{
    SplittingScheme, forest_ruth, splitting_by_id, splitting_catalogue, splitting_ids,
    symplectic_euler, symplectic_euler_x, verlet, yoshida4,
};
pub(crate) use tableau::IntegerTableau;
pub use tableau::{ButcherTableau, ExactTableau, MAX_STAGES};

/// A named Runge–Kutta method: its tableau, optional Shu–Osher form, and what the lecture says of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheme {
    id: String,
    name: String,
    description: String,
    citation: String,
    nominal_order: Option<u32>,
    tableau: ButcherTableau,
    shu_osher: Option<ShuOsher>,
}

impl Scheme {
    /// A scheme from its tableau. `nominal_order` is what the literature claims; the analysis
    /// checks it against the order conditions rather than trusting it.
    pub fn new(
        id: impl Into<String>,
        name: impl Into<String>,
        description: impl Into<String>,
        tableau: ButcherTableau,
    ) -> Self {
        Self {
            id: id.into(),
            name: name.into(),
            description: description.into(),
            citation: String::new(),
            nominal_order: None,
            tableau,
            shu_osher: None,
        }
    }

    /// A scheme defined by its Shu–Osher form; the Butcher tableau is derived from it.
    pub fn from_shu_osher(
        id: impl Into<String>,
        name: impl Into<String>,
        description: impl Into<String>,
        form: ShuOsher,
    ) -> Self {
        let mut s = Self::new(id, name, description, form.to_butcher());
        s.shu_osher = Some(form);
        s
    }

    /// Replace the tableau by the same method written exactly (for a method defined by its
    /// Shu–Osher form, whose Butcher entries are computed in floating point).
    pub(crate) fn with_exact_tableau(mut self, t: ButcherTableau) -> Self {
        debug_assert_eq!(t.stages(), self.tableau.stages());
        self.tableau = t;
        self
    }

    scheme_metadata!();

    /// The Butcher tableau.
    pub fn tableau(&self) -> &ButcherTableau {
        &self.tableau
    }

    /// The Shu–Osher form, for methods defined as convex combinations of Forward Euler steps.
    pub fn shu_osher(&self) -> Option<&ShuOsher> {
        self.shu_osher.as_ref()
    }

    /// The number of stages s.
    pub fn stages(&self) -> usize {
        self.tableau.stages()
    }

    /// v-evaluations per step for an explicit method (one per stage, one fewer for a
    /// first-same-as-last pair, [`ButcherTableau::is_fsal`]: its last slope is the next step's
    /// first). For implicit methods this is the number of stage solves; each costs as many
    /// evaluations as Newton needs.
    pub fn evaluations_per_step(&self) -> usize {
        let s = self.tableau.stages();
        if self.tableau.is_fsal() { s - 1 } else { s }
    }

    /// The embedded method of a pair, `(A, b̂, c)`, as a scheme of its own (id `<id>/embedded`),
    /// so that everything the analysis says of a scheme can be said of it; `None` without `b̂`.
    ///
    /// ```
    /// let dp = stepwise::scheme::dormand_prince();
    /// let e = dp.embedded_scheme().unwrap();
    /// assert_eq!(e.id(), "dormand-prince/embedded");
    /// assert_eq!(stepwise::analysis::order_of_accuracy(e.tableau()), 4);
    /// ```
    pub fn embedded_scheme(&self) -> Option<Scheme> {
        let t = self.tableau.embedded()?;
        let mut s = Scheme::new(
            format!("{}/embedded", self.id),
            format!("{} (embedded b̂)", self.name),
            format!("The embedded error-estimating weights of {}", self.name),
            t,
        )
        .with_citation(self.citation.clone());
        s.nominal_order = self.tableau.embedded_order();
        Some(s)
    }

    /// True when every stage is explicit.
    pub fn is_explicit(&self) -> bool {
        self.tableau.is_explicit()
    }
}

impl std::str::FromStr for Scheme {
    type Err = crate::error::SchemeError;

    /// Parse a catalogue spec such as `rk4` or `modified-euler:alpha=0.6`; see [`by_spec`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_spec(s)
    }
}
