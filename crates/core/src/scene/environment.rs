//! Environment light: radiance arriving from infinitely far away, stored as
//! an equirectangular (latitude–longitude) map of linear radiance.
//!
//! The mapping is Mitsuba 3's `envmap`, so renders compare with it
//! directly: a direction `d` maps to `(u, v) = (atan2(d.x, −d.z)/2π mod 1,
//! acos(d.y)/π)`: row 0 is straight up (+Y), u = 0 is −Z and u = ¼ is +X.
//! Radiance is interpolated bilinearly between texel centres (with
//! wrap-around in u).
//!
//! Next-event estimation samples it in proportion to luminance × the
//! texel's solid angle, piecewise constant per texel: an alias
//! table over the texels, then a uniform point in the chosen one; the
//! density in solid angle is `p_uv / (2π² sin θ)`. Photons leave from a disc
//! perpendicular to a sampled direction that covers the scene
//! (`photon::tracer`), Jensen's and pbrt-v4's construction.

use super::SceneDescription;
use crate::Rgb;
use crate::color::luminance;
use crate::sampling::AliasTable;
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

/// An environment map ready to shade and sample.
#[derive(Clone, Debug)]
pub struct Environment {
    width: u32,
    height: u32,
    /// Row-major, row 0 at the zenith; radiance × strength.
    texels: Vec<Rgb>,
    /// World → map directions (the map is turned about +Y).
    to_map: Mat3,
    to_world: Mat3,
    /// Texel choice for sampling, by luminance × solid angle.
    cells: AliasTable,
}

/// Why an environment could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvironmentError {
    #[error("environment map of {width}×{height} texels: both sides must be at least 1")]
    Empty { width: u32, height: u32 },
    #[error("environment map of {width}×{height} texels has {texels} texels, expected {expected}")]
    Size {
        width: u32,
        height: u32,
        texels: usize,
        expected: usize,
    },
    #[error("environment strength {0} must be a finite number ≥ 0")]
    Strength(f32),
    #[error("sun and sky: {0}")]
    Sky(String),
    #[error("environment rotation {0}° must be finite")]
    Rotation(f32),
    #[error("environment map {}: {reason}", path.display())]
    Read { path: PathBuf, reason: String },
    #[error(
        "environment map {}: {width}×{height} texels need {needed_mib} MiB, but only {available_mib} MiB of memory are available",
        path.display()
    )]
    Memory {
        path: PathBuf,
        width: u32,
        height: u32,
        needed_mib: u64,
        available_mib: u64,
    },
}

/// What lights a scene from infinitely far away.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum EnvironmentChoice {
    /// A uniform white environment when the file has no light of its own
    /// ([`has_own_light`]: a first image is never black for want of
    /// light); else none.
    #[default]
    Automatic,
    /// None, even for a file without lights (`--env none`).
    Off,
    /// An equirectangular map (`--env FILE.hdr|FILE.exr`), its radiance
    /// times `strength`, turned by `rotation_deg` about +Y.
    Map {
        path: PathBuf,
        strength: f32,
        rotation_deg: f32,
    },
    /// The built-in sun and sky (`--env sky`, `scene::sky`).
    Sky(super::Sky),
}

/// The map's direction at coordinates `uv` before any rotation: Mitsuba
/// 3's `envmap` mapping, row 0 (`v = 0`) straight up, `u = 0` towards −Z.
pub(super) fn map_direction(uv: Vec2) -> Vec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * uv.x).sin_cos();
    let (sin_theta, cos_theta) = (PI * uv.y).sin_cos();
    Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
}

/// Radiance of the environment that lights a file without lights.
pub const DEFAULT_ENVIRONMENT: Rgb = Rgb::ONE;

/// Gives `desc` the environment `choice` asks for. A file lit by the white
/// default, and texels read as 0, are said in `desc.warnings`.
pub fn light_scene(desc: &mut SceneDescription, choice: &EnvironmentChoice) -> Result<(), EnvironmentError> {
    match choice {
        EnvironmentChoice::Off => desc.environment = None,
        EnvironmentChoice::Automatic => {
            if desc.environment.is_none() && !has_own_light(desc) {
                desc.environment = Some(Environment::uniform(DEFAULT_ENVIRONMENT));
                desc.default_environment = true;
                desc.warnings.push(
                    "the file has no light (emissive textures aside): a uniform white environment lights it (--env none turns it off)"
                        .into(),
                );
            }
        }
        EnvironmentChoice::Map {
            path,
            strength,
            rotation_deg,
        } => {
            let (env, repaired) = load_environment(path, *strength, *rotation_deg)?;
            if repaired > 0 {
                desc.warnings.push(format!(
                    "environment map {}: {repaired} texels were NaN, infinite or negative and are read as 0",
                    path.display()
                ));
            }
            desc.environment = Some(env);
        }
        EnvironmentChoice::Sky(sky) => {
            sky.validate().map_err(EnvironmentError::Sky)?;
            let (env, sun) = sky.build();
            desc.environment = Some(env);
            desc.lights.push(sun);
        }
    }
    Ok(())
}

/// True when the file has a light of its own, as glTF viewers judge it: a
/// punctual light, or a triangle whose material emits without an emissive
/// texture. An emissive *texture* is a glowing detail (a helmet's visor, a
/// bottle's label), not what lights the model: a file whose only emission
/// is textured is shown under the default environment, as every viewer
/// shows it, instead of black but for its glowing parts.
pub fn has_own_light(desc: &SceneDescription) -> bool {
    let lamp = |material: u32| {
        desc.materials
            .get(material as usize)
            .is_some_and(|m| m.is_emissive() && m.emissive_texture.is_none())
    };
    let meshes = desc.world_meshes.iter().chain(&desc.meshes);
    !desc.lights.is_empty()
        || desc.triangles.iter().any(|t| lamp(t.material))
        || meshes.filter(|m| !m.triangles.is_empty()).any(|m| lamp(m.material))
}

/// Reads an equirectangular map (Radiance `.hdr` or OpenEXR, linear
/// radiance), after checking that it fits in the memory available.
pub fn load_environment(
    path: &Path,
    strength: f32,
    rotation_deg: f32,
) -> Result<(Environment, usize), EnvironmentError> {
    let read_error = |e: crate::ImageError| EnvironmentError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let (width, height) = crate::image_io::image_dimensions(path).map_err(read_error)?;
    // The decoded image (up to f32 RGBA), its RGB copy and the
    // environment built from it.
    let needed = width as u64 * height as u64 * (16 + 12) + environment_bytes(width, height);
    if let Some(available) = crate::sysinfo::memory_available()
        && needed > available
    {
        return Err(EnvironmentError::Memory {
            path: path.to_path_buf(),
            width,
            height,
            needed_mib: needed >> 20,
            available_mib: available >> 20,
        });
    }
    let image = crate::image_io::read_linear_image(path, needed).map_err(read_error)?;
    Environment::new(image.width, image.height, image.pixels, strength, rotation_deg)
}

/// Bytes an environment of `width × height` texels takes (texels, weights
/// and the alias table), for a memory check before it is built.
pub fn environment_bytes(width: u32, height: u32) -> u64 {
    width as u64 * height as u64 * (12 + 4 + 8)
}

impl Environment {
    /// The same radiance from every direction (the white furnace; the
    /// default light of a file that has none).
    pub fn uniform(radiance: Rgb) -> Environment {
        let (env, _) = Environment::new(1, 1, vec![radiance], 1.0, 0.0).expect("a 1×1 map is valid");
        env
    }

    /// An environment from `width × height` linear radiance texels (row 0
    /// straight up), scaled by `strength` and turned by `rotation_deg`
    /// about +Y (counter-clockwise seen from above). Texels that are not
    /// finite or are negative become 0; the second value counts them (the
    /// caller warns).
    pub fn new(
        width: u32,
        height: u32,
        texels: Vec<Rgb>,
        strength: f32,
        rotation_deg: f32,
    ) -> Result<(Environment, usize), EnvironmentError> {
        if width == 0 || height == 0 {
            return Err(EnvironmentError::Empty { width, height });
        }
        let expected = width as usize * height as usize;
        if texels.len() != expected {
            return Err(EnvironmentError::Size {
                width,
                height,
                texels: texels.len(),
                expected,
            });
        }
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(EnvironmentError::Strength(strength));
        }
        if !rotation_deg.is_finite() {
            return Err(EnvironmentError::Rotation(rotation_deg));
        }
        let mut repaired = 0;
        let texels: Vec<Rgb> = texels
            .into_iter()
            .map(|t| {
                if t.is_finite() && t.min_element() >= 0.0 {
                    t * strength
                } else {
                    repaired += 1;
                    Rgb::ZERO
                }
            })
            .collect();
        // Each texel's luminance times its solid angle, so the weights sum
        // to ∫ L dω of the piecewise-constant map.
        let weights: Vec<f32> = texels
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let row = (i / width as usize) as f32;
                let (top, bottom) = (PI * row / height as f32, PI * (row + 1.0) / height as f32);
                luminance(*t) * (top.cos() - bottom.cos()) * (2.0 * PI / width as f32)
            })
            .collect();
        let rotation = Mat3::from_rotation_y(rotation_deg.to_radians());
        Ok((
            Environment {
                width,
                height,
                texels,
                to_map: rotation.transpose(),
                to_world: rotation,
                cells: AliasTable::new(&weights),
            },
            repaired,
        ))
    }

    /// True when no direction has any radiance (nothing to sample).
    pub fn is_black(&self) -> bool {
        self.cells.is_empty() || self.cells.total() <= 0.0
    }

    /// Map coordinates of the world direction `d` (unit).
    fn uv(&self, d: Vec3) -> Vec2 {
        let m = self.to_map * d;
        let u = (m.x.atan2(-m.z) / (2.0 * PI)).rem_euclid(1.0);
        let v = m.y.clamp(-1.0, 1.0).acos() / PI;
        Vec2::new(u, v)
    }

    /// The world direction at map coordinates `uv`.
    fn direction(&self, uv: Vec2) -> Vec3 {
        self.to_world * map_direction(uv)
    }

    fn texel(&self, x: i64, y: i64) -> Rgb {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = x.rem_euclid(w);
        let y = y.clamp(0, h - 1);
        self.texels[(y * w + x) as usize]
    }

    /// Radiance arriving from direction `d` (unit, pointing away from the
    /// scene), bilinear between texel centres.
    pub fn radiance(&self, d: Vec3) -> Rgb {
        if !d.is_finite() {
            return Rgb::ZERO;
        }
        let uv = self.uv(d);
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0) * (1.0 - fx) + self.texel(x0 + 1, y0) * fx;
        let bottom = self.texel(x0, y0 + 1) * (1.0 - fx) + self.texel(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Density in solid angle of a texel's directions: `p_uv / (2π² sin θ)`
    /// with `p_uv` the texel's probability times the texel count.
    fn density(&self, cell: usize, sin_theta: f32) -> f32 {
        if sin_theta <= 0.0 {
            return 0.0;
        }
        let p_uv = self.cells.pmf(cell) * (self.width * self.height) as f32;
        p_uv / (2.0 * PI * PI * sin_theta)
    }

    /// A direction towards the environment, chosen by luminance, with its
    /// solid-angle density. `None` for a black environment.
    pub fn sample(&self, u_cell: f32, u: Vec2) -> Option<(Vec3, f32)> {
        if self.is_black() {
            return None;
        }
        let (cell, _) = self.cells.sample(u_cell);
        let (w, h) = (self.width as usize, self.height as usize);
        let (row, col) = (cell / w, cell % w);
        let uv = Vec2::new((col as f32 + u.x) / w as f32, (row as f32 + u.y) / h as f32);
        let pdf = self.density(cell, (PI * uv.y).sin());
        (pdf > 0.0 && pdf.is_finite()).then(|| (self.direction(uv), pdf))
    }

    /// The density with which [`Self::sample`] picks direction `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        if self.is_black() || !d.is_finite() {
            return 0.0;
        }
        let uv = self.uv(d);
        let col = ((uv.x * self.width as f32) as usize).min(self.width as usize - 1);
        let row = ((uv.y * self.height as f32) as usize).min(self.height as usize - 1);
        let sin_theta = (1.0 - (self.to_map * d).y.powi(2)).max(0.0).sqrt();
        self.density(row * self.width as usize + col, sin_theta)
    }

    /// Luminance power entering a scene of bounding radius `r`:
    /// `π r² ∫ L dω` (what the light sampler weighs it by).
    pub fn power(&self, r: f32) -> f32 {
        // The sampling weights sum to ∫ L dω.
        PI * r * r * self.cells.total() as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A smooth, non-uniform map (bright band, dark cap).
    fn test_map() -> Environment {
        let (w, h) = (64, 32);
        let texels = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
                Rgb::new(1.0 + 4.0 * (2.0 * PI * x).cos().max(0.0), 0.5 + y, 0.2 + y * y)
            })
            .collect();
        Environment::new(w as u32, h as u32, texels, 1.0, 30.0).unwrap().0
    }

    #[test]
    fn the_mapping_is_mitsubas() {
        let env = Environment::uniform(Rgb::ONE);
        let close = |a: Vec2, b: Vec2| (a - b).length() < 1e-5;
        assert!(close(env.uv(-Vec3::Z), Vec2::new(0.0, 0.5)));
        assert!(close(env.uv(Vec3::X), Vec2::new(0.25, 0.5)));
        assert!(close(env.uv(Vec3::Z), Vec2::new(0.5, 0.5)));
        assert!((env.uv(Vec3::Y).y).abs() < 1e-5);
        assert!((env.uv(-Vec3::Y).y - 1.0).abs() < 1e-5);
        // direction() inverts uv().
        let mut rng = Rng::for_key(1, 0, 0);
        let rotated = test_map();
        for _ in 0..1000 {
            let uv = Vec2::new(rng.uniform(), 0.01 + 0.98 * rng.uniform());
            assert!(close(rotated.uv(rotated.direction(uv)), uv), "{uv}");
        }
    }

    #[test]
    fn sampling_density_matches_pdf_and_integrates_to_one() {
        let env = test_map();
        let mut rng = Rng::for_key(2, 0, 0);
        for _ in 0..2000 {
            let (d, pdf) = env.sample(rng.uniform(), rng.uniform2()).unwrap();
            assert!((d.length() - 1.0).abs() < 1e-4);
            assert!((env.pdf(d) / pdf - 1.0).abs() < 1e-3, "{} vs {pdf}", env.pdf(d));
        }
        // ∫ pdf dω over the sphere = 1 (uniform sphere sampling estimate).
        let n = 200_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            sum += (env.pdf(d) * 4.0 * PI) as f64;
        }
        assert!((sum / n as f64 - 1.0).abs() < 0.01, "{}", sum / n as f64);
    }

    #[test]
    fn importance_sampling_estimates_the_radiance_integral() {
        // ∫ L dω by importance sampling against uniform sphere sampling.
        let env = test_map();
        let mut rng = Rng::for_key(3, 0, 0);
        let n = 200_000;
        let (mut is, mut uniform) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let (d, pdf) = env.sample(rng.uniform(), rng.uniform2()).unwrap();
            is += (luminance(env.radiance(d)) / pdf) as f64;
            let d = crate::sampling::uniform_sphere(rng.uniform2());
            uniform += (luminance(env.radiance(d)) * 4.0 * PI) as f64;
        }
        let (is, uniform) = (is / n as f64, uniform / n as f64);
        assert!((is / uniform - 1.0).abs() < 0.01, "{is} vs {uniform}");
        // power() is π r² times the same integral.
        assert!((env.power(1.0) as f64 / (PI as f64 * uniform) - 1.0).abs() < 0.02);
    }

    #[test]
    fn bad_texels_are_zeroed_and_counted_and_bad_sizes_refused() {
        let t = vec![
            Rgb::ONE,
            Rgb::splat(f32::NAN),
            Rgb::new(-1.0, 0.0, 0.0),
            Rgb::splat(f32::INFINITY),
        ];
        let (env, repaired) = Environment::new(2, 2, t, 2.0, 0.0).unwrap();
        assert_eq!(repaired, 3);
        assert!(env.texels.iter().all(|t| t.is_finite()));
        assert!(Environment::new(0, 0, vec![], 1.0, 0.0).is_err());
        assert!(Environment::new(2, 1, vec![Rgb::ONE], 1.0, 0.0).is_err());
        assert!(Environment::new(1, 1, vec![Rgb::ONE], f32::NAN, 0.0).is_err());
        assert!(Environment::uniform(Rgb::ZERO).is_black());
        assert_eq!(Environment::uniform(Rgb::ZERO).sample(0.5, Vec2::splat(0.5)), None);
    }
}
