//! The image as a sum of named light-transport components (AOVs), and the
//! films that accumulate passes: one list ([`Component::ALL`]) that the
//! renderer, the accumulation, `render --aov` and the viewer's component
//! views all iterate, so none of them can drop or rename one.

use crate::film::{Film, Image};
use crate::{Rgb, integrator::PassSums};
use glam::DVec3;
use std::ops::AddAssign;

/// One component of the photon mapper's image. The five sum to the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Component {
    /// Emitters seen directly.
    Emitted,
    /// Light sampled at the first non-specular surface seen directly.
    Direct,
    /// The caustic-map estimate there (paths `L S+ D E`).
    Caustic,
    /// Final gathering there (indirect diffuse light), or the global map
    /// seen directly in its diagnostic view.
    Indirect,
    /// Everything seen through at least one mirror or glass bounce.
    SpecularChain,
}

impl Component {
    pub const ALL: [Component; 5] = [
        Component::Emitted,
        Component::Direct,
        Component::Caustic,
        Component::Indirect,
        Component::SpecularChain,
    ];

    /// File-name style name (`render --aov` writes `NAME.exr`).
    pub fn name(self) -> &'static str {
        match self {
            Component::Emitted => "emitted",
            Component::Direct => "direct",
            Component::Caustic => "caustic",
            Component::Indirect => "indirect",
            Component::SpecularChain => "specular_chain",
        }
    }

    /// Position in [`Component::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One sample's (or one pass's summed) radiance, by component.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Components {
    pub emitted: Rgb,
    pub direct: Rgb,
    pub caustic: Rgb,
    pub indirect: Rgb,
    /// Everything seen through at least one camera-side specular bounce
    /// (mirror and glass reflections and refractions); the four components
    /// above count only surfaces seen directly, so the five sum to beauty.
    pub specular_chain: Rgb,
}

impl Components {
    pub fn get(&self, c: Component) -> Rgb {
        match c {
            Component::Emitted => self.emitted,
            Component::Direct => self.direct,
            Component::Caustic => self.caustic,
            Component::Indirect => self.indirect,
            Component::SpecularChain => self.specular_chain,
        }
    }

    pub fn get_mut(&mut self, c: Component) -> &mut Rgb {
        match c {
            Component::Emitted => &mut self.emitted,
            Component::Direct => &mut self.direct,
            Component::Caustic => &mut self.caustic,
            Component::Indirect => &mut self.indirect,
            Component::SpecularChain => &mut self.specular_chain,
        }
    }

    /// Zeroes every component that is not finite (counted in debug builds),
    /// so one bad sample never poisons the film.
    pub(crate) fn zero_nonfinite(&mut self) {
        for c in Component::ALL {
            let v = self.get_mut(c);
            if !v.is_finite() {
                super::note_nonfinite();
                *v = Rgb::ZERO;
            }
        }
    }

    /// What a diffuse surface reflects: direct, caustic and indirect.
    pub fn reflected(&self) -> Rgb {
        self.direct + self.caustic + self.indirect
    }

    /// The beauty value: the components summed in [`Component::ALL`]'s order.
    pub fn total(&self) -> Rgb {
        self.emitted + self.direct + self.caustic + self.indirect + self.specular_chain
    }
}

impl AddAssign for Components {
    fn add_assign(&mut self, rhs: Components) {
        for c in Component::ALL {
            *self.get_mut(c) += rhs.get(c);
        }
    }
}

/// Component films, indexed by [`Component`].
#[derive(Clone, Debug)]
pub struct ComponentFilms([Film; 5]);

impl ComponentFilms {
    pub fn new(width: u32, height: u32) -> ComponentFilms {
        ComponentFilms(std::array::from_fn(|_| Film::new(width, height)))
    }

    pub fn get(&self, c: Component) -> &Film {
        &self.0[c.index()]
    }

    /// Every component with its film, in [`Component::ALL`]'s order.
    pub fn iter(&self) -> impl Iterator<Item = (Component, &Film)> {
        Component::ALL.into_iter().zip(self.0.iter())
    }
}

/// The image being refined: the passes added up, per component when the
/// method has components.
#[derive(Clone, Debug)]
pub struct Accumulation {
    pub size: (u32, u32),
    pub beauty: Film,
    /// `None` until a pass with components arrives (the path tracer has none).
    pub components: Option<ComponentFilms>,
    pub passes: u32,
}

impl Accumulation {
    pub fn new(size: (u32, u32)) -> Accumulation {
        Accumulation {
            size,
            beauty: Film::new(size.0, size.1),
            components: None,
            passes: 0,
        }
    }

    /// Adds a pass of `spp` samples per pixel; a pass of another size is
    /// refused (returns false).
    pub fn add(&mut self, sums: &PassSums, spp: u64) -> bool {
        let (w, h) = self.size;
        if sums.len() != w as usize * h as usize {
            return false;
        }
        match sums {
            PassSums::Radiance(v) => self.beauty.add_pass(v, spp),
            PassSums::Components(v) => {
                let films = self.components.get_or_insert_with(|| ComponentFilms::new(w, h));
                for (c, film) in Component::ALL.into_iter().zip(films.0.iter_mut()) {
                    let values: Vec<DVec3> = v.iter().map(|s| s.get(c).as_dvec3()).collect();
                    film.add_pass(&values, spp);
                }
                let total: Vec<DVec3> = v.iter().map(|s| s.total().as_dvec3()).collect();
                self.beauty.add_pass(&total, spp);
            }
        }
        self.passes += 1;
        true
    }

    /// Row `y` alone: an accumulation one row high with the same passes
    /// (a viewer adds a finished row of the pass in flight to it).
    pub fn row(&self, y: u32) -> Accumulation {
        Accumulation {
            size: (self.size.0, 1),
            beauty: self.beauty.row(y),
            components: self
                .components
                .as_ref()
                .map(|f| ComponentFilms(std::array::from_fn(|i| f.0[i].row(y)))),
            passes: self.passes,
        }
    }

    /// The mean image of a component so far (`None`: the beauty image);
    /// `None` when this render has no such component.
    pub fn image(&self, c: Option<Component>) -> Option<Image> {
        match c {
            None => Some(self.beauty.image()),
            Some(c) => self.components.as_ref().map(|f| f.get(c).image()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(v: f32) -> Components {
        let mut c = Components::default();
        for (i, k) in Component::ALL.into_iter().enumerate() {
            *c.get_mut(k) = Rgb::splat(v * (i + 1) as f32);
        }
        c
    }

    #[test]
    fn components_add_up_to_beauty_and_passes_average() {
        let mut acc = Accumulation::new((2, 1));
        assert!(acc.add(&PassSums::Components(vec![sample(1.0), sample(0.0)]), 1));
        assert!(acc.add(&PassSums::Components(vec![sample(3.0), sample(0.0)]), 1));
        assert!(!acc.add(&PassSums::Components(vec![sample(1.0)]), 1), "wrong size");
        assert_eq!(acc.passes, 2);
        // Mean of 1 and 3 is 2; components 1..5 of it sum to 2·15.
        assert!((acc.image(None).unwrap().get(0, 0).x - 30.0).abs() < 1e-5);
        let sum: f32 = Component::ALL
            .into_iter()
            .map(|c| acc.image(Some(c)).unwrap().get(0, 0).x)
            .sum();
        assert!((sum - 30.0).abs() < 1e-5);
        assert!((acc.image(Some(Component::Caustic)).unwrap().get(0, 0).x - 6.0).abs() < 1e-5);
        let mut pt = Accumulation::new((2, 1));
        assert!(pt.add(&PassSums::Radiance(vec![DVec3::ONE, DVec3::ZERO]), 1));
        assert!(pt.image(Some(Component::Caustic)).is_none());
    }

    #[test]
    fn every_component_has_its_own_name_and_slot() {
        let mut names: Vec<_> = Component::ALL.iter().map(|c| c.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 5);
        assert!(Component::ALL.iter().enumerate().all(|(i, c)| c.index() == i));
        let mut a = sample(1.0);
        a += sample(2.0);
        assert_eq!(a, sample(3.0));
        assert_eq!(a.total(), Rgb::splat(3.0 * 15.0));
    }
}
