//! Per-particle attributes and their structure-of-arrays storage.
//!
//! A particle always has an id and a position; every other attribute is a column that exists only
//! when an active effect declares that it reads or writes it (bevy_hanabi's modifiers declare their
//! attributes the same way). A scene without cooling therefore stores no temperature column.
//!
//! See [`Particles`].

use std::fmt;

/// One per-particle quantity. Vector attributes occupy three `f64` per particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Attribute {
    /// Position `x` (m), three components.
    Position,
    /// Velocity `dx/dt` (m/s), three components; present only for second-order motion.
    Velocity,
    /// Time since birth (s).
    Age,
    /// Age at which the particle dies (s).
    Lifetime,
    /// Temperature (K).
    Temperature,
    /// Radius used for drawing (m).
    Radius,
    /// Mass (kg); forces are divided by it.
    Mass,
}

impl Attribute {
    /// Every attribute in storage (and dump-column) order.
    pub const ALL: [Attribute; 7] = [
        Attribute::Position,
        Attribute::Velocity,
        Attribute::Age,
        Attribute::Lifetime,
        Attribute::Temperature,
        Attribute::Radius,
        Attribute::Mass,
    ];

    /// Number of `f64` per particle.
    pub fn width(self) -> usize {
        match self {
            Attribute::Position | Attribute::Velocity => 3,
            _ => 1,
        }
    }

    /// The snake-case name used in scene files and dump headers.
    pub fn name(self) -> &'static str {
        match self {
            Attribute::Position => "position",
            Attribute::Velocity => "velocity",
            Attribute::Age => "age",
            Attribute::Lifetime => "lifetime",
            Attribute::Temperature => "temperature",
            Attribute::Radius => "radius",
            Attribute::Mass => "mass",
        }
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Attribute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of attributes (a bit set over [`Attribute::ALL`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AttributeSet(u32);

impl AttributeSet {
    /// The empty set.
    pub fn new() -> Self {
        AttributeSet(0)
    }

    /// The set with `a` added.
    pub fn with(mut self, a: Attribute) -> Self {
        self.insert(a);
        self
    }

    /// Add `a`.
    pub fn insert(&mut self, a: Attribute) {
        self.0 |= 1 << a.index();
    }

    /// Add every attribute of `list`.
    pub fn extend(&mut self, list: &[Attribute]) {
        for &a in list {
            self.insert(a);
        }
    }

    /// True when `a` is in the set.
    pub fn contains(self, a: Attribute) -> bool {
        self.0 & (1 << a.index()) != 0
    }

    /// The members in [`Attribute::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Attribute> {
        Attribute::ALL
            .into_iter()
            .filter(move |&a| self.contains(a))
    }

    /// `f64` per particle over the members.
    pub fn floats_per_particle(self) -> usize {
        self.iter().map(Attribute::width).sum()
    }
}

/// Structure-of-arrays particle storage: an id column and one `f64` column per active attribute.
///
/// Vector attributes are stored interleaved (`x0 y0 z0 x1 y1 z1 …`), so a column is the flat
/// slice an integrator steps. Removing dead particles compacts every column in one pass that keeps
/// the survivors' order (O(N) per frame), and ids are never reused, so output stays stable.
///
/// ```
/// # use stepwise::particles::{Attribute, AttributeSet, Particles};
/// let set = AttributeSet::new().with(Attribute::Position).with(Attribute::Age);
/// let mut p = Particles::new(set);
/// assert!(p.column(Attribute::Temperature).is_none()); // no cooling, no temperature column
/// let id = p.push(|a| match a { Attribute::Position => vec![1.0, 2.0, 3.0], _ => vec![0.0] });
/// assert_eq!((id, p.len()), (0, 1));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Particles {
    attributes: AttributeSet,
    ids: Vec<u64>,
    columns: [Option<Vec<f64>>; 7],
    next_id: u64,
}

impl Particles {
    /// Empty storage with exactly the columns of `attributes` (position is always added).
    pub fn new(attributes: AttributeSet) -> Self {
        let attributes = attributes.with(Attribute::Position);
        let columns =
            std::array::from_fn(|i| attributes.contains(Attribute::ALL[i]).then(Vec::<f64>::new));
        Particles {
            attributes,
            ids: Vec::new(),
            columns,
            next_id: 0,
        }
    }

    /// The attributes that have a column.
    pub fn attributes(&self) -> AttributeSet {
        self.attributes
    }

    /// Number of live particles.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when no particle is alive.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The stable ids, in storage order.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }

    /// The column of `a`, or `None` when no active effect uses it.
    pub fn column(&self, a: Attribute) -> Option<&[f64]> {
        self.columns[a.index()].as_deref()
    }

    /// The column of `a`, mutable.
    pub fn column_mut(&mut self, a: Attribute) -> Option<&mut [f64]> {
        self.columns[a.index()].as_deref_mut()
    }

    /// Every column at once, mutable, indexed like [`Attribute::ALL`] (`None` where not stored),
    /// so that several columns can be split into the same chunks of particles.
    pub(crate) fn columns_mut(&mut self) -> [Option<&mut [f64]>; 7] {
        self.columns.each_mut().map(|c| c.as_deref_mut())
    }

    /// Append one particle; `value(a)` gives the `a.width()` floats of every stored attribute.
    /// Returns the new particle's id.
    pub fn push(&mut self, mut value: impl FnMut(Attribute) -> Vec<f64>) -> u64 {
        for a in self.attributes.iter() {
            let v = value(a);
            debug_assert_eq!(v.len(), a.width(), "attribute {a}");
            let col = self.columns[a.index()].as_mut().expect("column exists");
            col.extend((0..a.width()).map(|k| v.get(k).copied().unwrap_or(0.0)));
        }
        let id = self.next_id;
        self.next_id += 1;
        self.ids.push(id);
        id
    }

    /// Keep the particles with `alive[i]`, preserving their order; one pass over every column.
    /// Returns the number removed.
    pub fn retain(&mut self, alive: &[bool]) -> usize {
        assert_eq!(alive.len(), self.len(), "one flag per particle");
        let before = self.len();
        if alive.iter().all(|&a| a) {
            return 0;
        }
        compact(&mut self.ids, alive, 1);
        for a in Attribute::ALL {
            if let Some(col) = self.columns[a.index()].as_mut() {
                compact(col, alive, a.width());
            }
        }
        before - self.len()
    }

    /// Bytes per live particle of the active columns and the id (the attributes' own size).
    pub fn bytes_per_particle(&self) -> usize {
        8 + 8 * self.attributes.floats_per_particle()
    }

    /// Bytes actually allocated by the id and every column (capacity, not length).
    pub fn allocated_bytes(&self) -> usize {
        let cols: usize = self
            .columns
            .iter()
            .flatten()
            .map(|c| c.capacity() * 8)
            .sum();
        self.ids.capacity() * 8 + cols
    }

    /// Make room for `additional` more particles, growing by at most an eighth beyond need, so
    /// spare capacity stays below 12.5% of the live count (plus the newborns).
    pub fn reserve(&mut self, additional: usize) {
        let want = self.len() + additional;
        if self.ids.capacity() >= want {
            return;
        }
        let extra = additional + self.len() / 8;
        self.ids.reserve_exact(extra);
        for a in Attribute::ALL {
            if let Some(col) = self.columns[a.index()].as_mut() {
                col.reserve_exact(extra * a.width());
            }
        }
    }

    /// Release spare capacity when more than a third of it is unused (after many deaths).
    pub fn shrink(&mut self) {
        let n = self.len();
        if self.ids.capacity() > n + n / 3 + 64 {
            let keep = n + n / 8;
            self.ids.shrink_to(keep);
            for a in Attribute::ALL {
                if let Some(col) = self.columns[a.index()].as_mut() {
                    col.shrink_to(keep * a.width());
                }
            }
        }
    }
}

/// Stable in-place compaction of a column of `width`-float records.
fn compact<T: Copy>(col: &mut Vec<T>, alive: &[bool], width: usize) {
    let mut w = 0;
    for (i, &keep) in alive.iter().enumerate() {
        if keep {
            if w != i {
                // (an element loop, not copy_within: no library call per particle)
                for j in 0..width {
                    col[w * width + j] = col[i * width + j];
                }
            }
            w += 1;
        }
    }
    col.truncate(w * width);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_order_and_ids() {
        let set = AttributeSet::new().with(Attribute::Temperature);
        let mut p = Particles::new(set);
        for i in 0..5 {
            let f = i as f64;
            p.push(|a| match a {
                Attribute::Position => vec![f, 10.0 * f, 100.0 * f],
                _ => vec![-f],
            });
        }
        let removed = p.retain(&[true, false, true, false, true]);
        assert_eq!(removed, 2);
        assert_eq!(p.ids(), &[0, 2, 4]);
        assert_eq!(
            p.column(Attribute::Temperature).unwrap(),
            &[-0.0, -2.0, -4.0]
        );
        assert_eq!(
            p.column(Attribute::Position).unwrap(),
            &[0.0, 0.0, 0.0, 2.0, 20.0, 200.0, 4.0, 40.0, 400.0]
        );
        let id = p.push(|a| vec![0.0; a.width()]);
        assert_eq!(id, 5, "ids are never reused");
    }
}
