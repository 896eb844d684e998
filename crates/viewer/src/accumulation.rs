//! The image being refined: pass results from the worker added up per
//! component. Owned by the UI thread; adding a pass is a few additions per
//! pixel, so it never stalls a frame.

use photonmap::glam::DVec3;
use photonmap::integrator::Components;
use photonmap::{Film, Image};

/// One pass's per-pixel sums, as the worker sends them.
#[derive(Clone, Debug)]
pub enum PassData {
    /// Photon mapper: sums by component, `spp` samples per pixel.
    PhotonMapper { sums: Vec<Components>, spp: u64 },
    /// Path tracer: radiance sums, `spp` samples per pixel.
    PathTracer { sums: Vec<DVec3>, spp: u64 },
}

/// A component image the photon mapper produces (or the whole image).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    Beauty,
    Emitted,
    Direct,
    Caustic,
    /// Indirect diffuse light: final gathering (or the global map viewed directly).
    Indirect,
    /// Everything seen through mirrors and glass.
    SpecularChain,
}

/// Accumulated films of one render (one generation of the worker).
#[derive(Clone, Debug)]
pub struct Accumulation {
    pub size: (u32, u32),
    pub beauty: Film,
    /// Per-component films; `None` for the path tracer.
    pub components: Option<[Film; 5]>,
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

    /// Adds a pass; a pass of the wrong size is refused (returns false).
    pub fn add(&mut self, data: &PassData) -> bool {
        let n = self.size.0 as usize * self.size.1 as usize;
        match data {
            PassData::PhotonMapper { sums, spp } => {
                if sums.len() != n {
                    return false;
                }
                let (w, h) = self.size;
                let films = self
                    .components
                    .get_or_insert_with(|| std::array::from_fn(|_| Film::new(w, h)));
                let picks: [fn(&Components) -> photonmap::Rgb; 5] = [
                    |c| c.emitted,
                    |c| c.direct,
                    |c| c.caustic,
                    |c| c.indirect,
                    |c| c.specular_chain,
                ];
                for (film, pick) in films.iter_mut().zip(picks) {
                    let v: Vec<DVec3> = sums.iter().map(|c| pick(c).as_dvec3()).collect();
                    film.add_pass(&v, *spp);
                }
                let total: Vec<DVec3> = sums.iter().map(|c| c.total().as_dvec3()).collect();
                self.beauty.add_pass(&total, *spp);
            }
            PassData::PathTracer { sums, spp } => {
                if sums.len() != n {
                    return false;
                }
                self.beauty.add_pass(sums, *spp);
            }
        }
        self.passes += 1;
        true
    }

    /// The mean image of a component so far; `None` when this render has
    /// no such component (the path tracer has only the beauty image).
    pub fn image(&self, c: Component) -> Option<Image> {
        let index = match c {
            Component::Beauty => return Some(self.beauty.image()),
            Component::Emitted => 0,
            Component::Direct => 1,
            Component::Caustic => 2,
            Component::Indirect => 3,
            Component::SpecularChain => 4,
        };
        self.components.as_ref().map(|f| f[index].image())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use photonmap::Rgb;

    #[test]
    fn components_add_up_to_beauty_and_passes_average() {
        let mut acc = Accumulation::new((2, 1));
        let c = |v: f32| Components {
            emitted: Rgb::splat(v),
            direct: Rgb::splat(2.0 * v),
            caustic: Rgb::splat(3.0 * v),
            indirect: Rgb::splat(4.0 * v),
            specular_chain: Rgb::ZERO,
        };
        assert!(acc.add(&PassData::PhotonMapper {
            sums: vec![c(1.0), c(0.0)],
            spp: 1
        }));
        assert!(acc.add(&PassData::PhotonMapper {
            sums: vec![c(3.0), c(0.0)],
            spp: 1
        }));
        assert!(!acc.add(&PassData::PhotonMapper {
            sums: vec![c(1.0)],
            spp: 1
        }));
        assert_eq!(acc.passes, 2);
        let beauty = acc.image(Component::Beauty).unwrap();
        assert!((beauty.get(0, 0).x - 20.0).abs() < 1e-5);
        assert!((acc.image(Component::Caustic).unwrap().get(0, 0).x - 6.0).abs() < 1e-5);
        let pt = Accumulation::new((2, 1));
        assert!(pt.image(Component::Caustic).is_none());
    }
}
