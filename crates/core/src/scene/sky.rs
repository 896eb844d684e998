//! A built-in sun and sky (`--env sky`): so a model can be seen under
//! directional light without an HDR file.
//!
//! The sky is Preetham, Shirley and Smits's analytic model ("A Practical
//! Analytic Model for Daylight", SIGGRAPH 1999): luminance and CIE
//! chromaticity from the Perez distribution `F(θ, γ) = (1 + A e^{B/cos θ})
//! (1 + C e^{Dγ} + E cos²γ)` (θ from the zenith, γ from the sun), scaled
//! to the zenith values of the paper's fits, for turbidity `T`. The sun is
//! a directional light: the solar spectrum (a 5778 K black body) through
//! Rayleigh and Ångström aerosol extinction along the air mass of its
//! elevation (the paper's appendix, less ozone and water vapour), in
//! colour through Wyman, Sloan and Shirley's analytic CIE fits. Sun and
//! sky keep their physical ratio (the extraterrestrial solar illuminance,
//! 128 klx, against the sky's kcd/m²) and are scaled together so that a
//! horizontal white surface receives the irradiance π — what the uniform
//! white default environment gives it — so images are as bright as under
//! the default. Below the horizon: a grey ground of albedo
//! [`GROUND_ALBEDO`] lit by both.

use super::environment::map_direction;
use super::{Environment, PunctualLight};
use crate::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

/// Where the sun is and how clear the air: `--sun-elevation`,
/// `--sun-azimuth`, turbidity 3 (a clear day).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    /// Degrees above the horizon, in (0, 90].
    pub sun_elevation_deg: f32,
    /// Degrees about +Y from +Z towards +X: 0 puts the sun behind a camera
    /// that looks down −Z (as the default camera does), lighting what it
    /// sees.
    pub sun_azimuth_deg: f32,
    /// Preetham's turbidity, in [2, 10].
    pub turbidity: f32,
}

impl Default for Sky {
    fn default() -> Self {
        Sky {
            sun_elevation_deg: 45.0,
            sun_azimuth_deg: 30.0,
            turbidity: 3.0,
        }
    }
}

/// Albedo of the ground below the horizon.
pub const GROUND_ALBEDO: f32 = 0.2;

/// Size of the sky's equirectangular map.
const MAP: (u32, u32) = (256, 128);

/// Extraterrestrial solar illuminance, klx.
const SOLAR_ILLUMINANCE_KLX: f32 = 128.0;

impl Sky {
    /// Unit direction towards the sun.
    pub fn sun_direction(&self) -> Vec3 {
        let (el, az) = (self.sun_elevation_deg.to_radians(), self.sun_azimuth_deg.to_radians());
        Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos())
    }

    /// Checks the parameters, naming the flag that is out of range.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.sun_elevation_deg > 0.0 && self.sun_elevation_deg <= 90.0) {
            return Err(format!("--sun-elevation {} is not in (0, 90]", self.sun_elevation_deg));
        }
        if !self.sun_azimuth_deg.is_finite() {
            return Err(format!("--sun-azimuth {} is not finite", self.sun_azimuth_deg));
        }
        if !(2.0..=10.0).contains(&self.turbidity) {
            return Err(format!("turbidity {} is not in [2, 10]", self.turbidity));
        }
        Ok(())
    }

    /// The sky as an environment map and the sun as a directional light,
    /// in the units described at the top of this module.
    pub fn build(&self) -> (Environment, PunctualLight) {
        let (texels, irradiance) = self.texels_and_sun();
        let (env, _) = Environment::new(MAP.0, MAP.1, texels, 1.0, 0.0).expect("the sky map is valid");
        let light = PunctualLight::Directional {
            direction: -self.sun_direction(),
            irradiance,
        };
        (env, light)
    }

    /// The sky map's texels ([`MAP`], row 0 straight up, the environment's
    /// mapping) and the sun's irradiance at normal incidence, scaled
    /// together so a horizontal white surface receives π.
    fn texels_and_sun(&self) -> (Vec<Rgb>, Rgb) {
        let (w, h) = MAP;
        let sun = self.sun_direction();
        let perez = Perez::new(self.turbidity, sun);
        // The sky above the horizon in kcd/m², linear sRGB.
        let mut texels: Vec<Rgb> = (0..w * h)
            .map(|i| {
                let uv = glam::Vec2::new(((i % w) as f32 + 0.5) / w as f32, ((i / w) as f32 + 0.5) / h as f32);
                let d = map_direction(uv);
                if d.y > 0.0 { perez.radiance(d) } else { Rgb::ZERO }
            })
            .collect();
        let sun_klx = self.sun_colour() * SOLAR_ILLUMINANCE_KLX;
        let total = horizontal_illuminance(&texels, w, h) + crate::color::luminance(sun_klx) * sun.y;
        let scale = PI / total;
        for (i, t) in texels.iter_mut().enumerate() {
            let below = (i as u32 / w) >= h / 2;
            *t = if below { Rgb::splat(GROUND_ALBEDO) } else { *t * scale };
        }
        (texels, sun_klx * scale)
    }

    /// The sun's colour at the ground: transmittance of the air along its
    /// path times the solar spectrum, as linear sRGB whose luminance is
    /// the share of the solar illuminance that arrives.
    fn sun_colour(&self) -> Rgb {
        let elevation = self.sun_elevation_deg;
        let zenith_deg = 90.0 - elevation;
        // Kasten's air mass (the paper's formula).
        let m = 1.0 / (zenith_deg.to_radians().cos() + 0.15 * (93.885 - zenith_deg).powf(-1.253));
        let beta = 0.04608 * self.turbidity - 0.04586;
        let (mut xyz, mut xyz0) = (Vec3::ZERO, Vec3::ZERO);
        for step in 0..=80 {
            let nm = 380.0 + 5.0 * step as f32;
            let um = nm / 1000.0;
            let tau = (-m * (0.008735 * um.powf(-4.08) + beta * um.powf(-1.3))).exp();
            let s = black_body(nm, 5778.0);
            let cmf = cie_1931(nm);
            xyz += cmf * s * tau;
            xyz0 += cmf * s;
        }
        xyz_to_srgb(xyz / xyz0.y)
    }
}

/// The Perez distributions of luminance and chromaticity for one sun.
struct Perez {
    y: [f32; 5],
    x: [f32; 5],
    yc: [f32; 5],
    zenith: Vec3,
    sun: Vec3,
    theta_s: f32,
}

impl Perez {
    fn new(t: f32, sun: Vec3) -> Perez {
        let theta_s = sun.y.clamp(-1.0, 1.0).acos();
        let lin = |a: [(f32, f32); 5]| a.map(|(k, c)| k * t + c);
        let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
        let y_z = (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192;
        let poly = |m: [[f32; 4]; 3]| {
            let th = [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0];
            let row = |r: [f32; 4]| r.iter().zip(th).map(|(a, b)| a * b).sum::<f32>();
            t * t * row(m[0]) + t * row(m[1]) + row(m[2])
        };
        let x_z = poly([
            [0.0017, -0.0037, 0.0021, 0.0],
            [-0.0290, 0.0638, -0.0320, 0.0039],
            [0.1169, -0.2120, 0.0605, 0.2589],
        ]);
        let yc_z = poly([
            [0.0028, -0.0061, 0.0032, 0.0],
            [-0.0421, 0.0897, -0.0415, 0.0052],
            [0.1535, -0.2676, 0.0667, 0.2669],
        ]);
        Perez {
            y: lin([
                (0.1787, -1.4630),
                (-0.3554, 0.4275),
                (-0.0227, 5.3251),
                (0.1206, -2.5771),
                (-0.0670, 0.3703),
            ]),
            x: lin([
                (-0.0193, -0.2592),
                (-0.0665, 0.0008),
                (-0.0004, 0.2125),
                (-0.0641, -0.8989),
                (-0.0033, 0.0452),
            ]),
            yc: lin([
                (-0.0167, -0.2608),
                (-0.0950, 0.0092),
                (-0.0079, 0.2102),
                (-0.0441, -1.6537),
                (-0.0109, 0.0529),
            ]),
            zenith: Vec3::new(y_z, x_z, yc_z),
            sun,
            theta_s,
        }
    }

    /// `F(θ, γ)` of coefficients `c`.
    fn f(c: &[f32; 5], cos_theta: f32, gamma: f32) -> f32 {
        (1.0 + c[0] * (c[1] / cos_theta.max(1e-3)).exp())
            * (1.0 + c[2] * (c[3] * gamma).exp() + c[4] * gamma.cos().powi(2))
    }

    /// Sky radiance from direction `d` (above the horizon), kcd/m², linear
    /// sRGB.
    fn radiance(&self, d: Vec3) -> Rgb {
        let gamma = d.dot(self.sun).clamp(-1.0, 1.0).acos();
        let at = |c: &[f32; 5], z: f32| z * Self::f(c, d.y, gamma) / Self::f(c, 1.0, self.theta_s);
        let lum = at(&self.y, self.zenith.x);
        let (x, y) = (at(&self.x, self.zenith.y), at(&self.yc, self.zenith.z));
        xyz_to_srgb(Vec3::new(x / y * lum, lum, (1.0 - x - y) / y * lum))
    }
}

/// `∫ L_Y cos θ dω` over the upper hemisphere of an equirectangular map
/// (row 0 straight up): the illuminance on a horizontal surface.
fn horizontal_illuminance(texels: &[Rgb], w: u32, h: u32) -> f32 {
    texels
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let row = (i / w as usize) as f32;
            let (top, bottom) = (PI * row / h as f32, PI * (row + 1.0) / h as f32);
            let cos = (0.5 * (top + bottom)).cos().max(0.0);
            crate::color::luminance(*t) * cos * (top.cos() - bottom.cos()) * (2.0 * PI / w as f32)
        })
        .sum()
}

/// Planck's law at `nm`, relative units.
fn black_body(nm: f32, kelvin: f32) -> f32 {
    let l = nm * 1e-9;
    let c = 1.4388e-2 / (l * kelvin);
    1.0 / (l.powi(5) * (c.exp() - 1.0)) * 1e-30
}

/// The CIE 1931 colour matching functions at `nm`: Wyman, Sloan and
/// Shirley's multi-lobe fit ("Simple Analytic Approximations to the CIE
/// XYZ Color Matching Functions", JCGT 2013).
fn cie_1931(nm: f32) -> Vec3 {
    let g = |mu: f32, s1: f32, s2: f32| {
        let t = (nm - mu) / if nm < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    Vec3::new(
        1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7) - 0.065 * g(501.1, 20.4, 26.2),
        0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
        1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8),
    )
}

/// CIE XYZ to linear sRGB (D65), negative parts clipped.
fn xyz_to_srgb(c: Vec3) -> Rgb {
    Rgb::new(
        3.2406 * c.x - 1.5372 * c.y - 0.4986 * c.z,
        -0.9689 * c.x + 1.8758 * c.y + 0.0415 * c.z,
        0.0557 * c.x - 0.2040 * c.y + 1.0570 * c.z,
    )
    .max(Rgb::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sun where its angles say, lighting what a camera looking down
    /// −Z sees at azimuth 0.
    #[test]
    fn the_sun_is_where_its_elevation_and_azimuth_put_it() {
        let at = |el: f32, az: f32| {
            Sky {
                sun_elevation_deg: el,
                sun_azimuth_deg: az,
                ..Sky::default()
            }
            .sun_direction()
        };
        assert!((at(90.0, 0.0) - Vec3::Y).length() < 1e-6);
        assert!((at(30.0, 0.0) - Vec3::new(0.0, 0.5, 0.75f32.sqrt())).length() < 1e-6);
        assert!((at(0.0001, 90.0) - Vec3::X).length() < 1e-4);
    }

    /// Preetham's zenith luminance at T = 3 and the sun 45° up is 7.34
    /// kcd/m² (the paper's fit, worked by hand); the sky is brightest
    /// towards the sun and brighter at the horizon than at the zenith
    /// opposite it; its colour is blue at the zenith.
    #[test]
    fn the_sky_follows_preethams_distribution() {
        let sky = Sky {
            sun_azimuth_deg: 0.0,
            ..Sky::default()
        };
        let perez = Perez::new(sky.turbidity, sky.sun_direction());
        assert!((perez.zenith.x - 7.34).abs() < 0.02, "{}", perez.zenith.x);
        let lum = |d: Vec3| crate::color::luminance(perez.radiance(d.normalize()));
        let zenith = lum(Vec3::Y);
        assert!((zenith - perez.zenith.x).abs() < 0.2, "{zenith}");
        let near_sun = lum(sky.sun_direction() + Vec3::new(0.0, 0.05, 0.0));
        let away_horizon = lum(Vec3::new(0.0, 0.05, -1.0));
        assert!(
            near_sun > 3.0 * zenith && away_horizon > zenith,
            "{near_sun} {away_horizon} {zenith}"
        );
        let c = perez.radiance(Vec3::Y);
        assert!(c.z > c.y && c.y > c.x, "zenith colour {c}");
    }

    /// Sun and sky give a horizontal white surface the irradiance π at any
    /// elevation; the sun's share grows with it (to 60°) and a low sun is
    /// redder (through more air); the ground is grey.
    #[test]
    fn sun_and_sky_light_a_horizontal_surface_like_the_default_environment() {
        let mut last_share = 0.0;
        for el in [10.0, 30.0, 60.0, 90.0] {
            let sky = Sky {
                sun_elevation_deg: el,
                ..Sky::default()
            };
            let (texels, sun) = sky.texels_and_sun();
            let sun_e = crate::color::luminance(sun) * sky.sun_direction().y;
            let sky_e = horizontal_illuminance(&texels, MAP.0, MAP.1);
            assert!(
                (sun_e + sky_e - PI).abs() < 1e-3 * PI,
                "{el}°: sun {sun_e} + sky {sky_e}"
            );
            let share = sun_e / PI;
            // 0.24, 0.60, 0.71, 0.70: Preetham's zenith luminance grows
            // steeply for a sun near the zenith, so the share stops rising.
            assert!((0.2..0.8).contains(&share), "{el}°: sun share {share}");
            assert!(
                el > 60.0 || share > last_share,
                "{el}°: sun share {share} ≤ {last_share}"
            );
            last_share = share;
            assert_eq!(*texels.last().unwrap(), Rgb::splat(GROUND_ALBEDO));
        }
        let colour = |el| {
            Sky {
                sun_elevation_deg: el,
                ..Sky::default()
            }
            .sun_colour()
        };
        let (low, high) = (colour(5.0), colour(60.0));
        assert!(
            low.x / low.z > 1.5 * (high.x / high.z),
            "a low sun is redder: {low} vs {high}"
        );
        let (env, sun) = Sky::default().build();
        assert!(matches!(sun, PunctualLight::Directional { .. }));
        assert_eq!(env.radiance(-Vec3::Y), Rgb::splat(GROUND_ALBEDO));
    }

    #[test]
    fn out_of_range_parameters_are_refused_by_name() {
        let bad = Sky {
            sun_elevation_deg: -5.0,
            ..Sky::default()
        };
        assert!(bad.validate().unwrap_err().contains("--sun-elevation"));
        assert!(Sky::default().validate().is_ok());
    }
}
