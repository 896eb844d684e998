//! The image area: the render (or why there is none), camera input, the
//! split handle, photon and probe overlays, and the error line.

use super::colour;
use crate::command::Command;
use crate::overlay::{disc_outline, flux_colour, project};
use crate::palette;
use crate::state::ViewerState;
use crate::view::View;
use crate::worker::PhotonSample;
use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, Vec2 as EVec2};
use photonmap::glam::{Vec2, Vec3};
use photonmap::integrator::Probe;
use photonmap::scene::Camera;

/// Draws the image area; returns its size (the render follows it) and the
/// commands of its input.
pub fn show(ui: &mut egui::Ui, state: &ViewerState, texture: Option<&egui::TextureHandle>) -> (EVec2, Vec<Command>) {
    let mut out = Vec::new();
    message_line(ui, state, &mut out);
    let area = ui.available_size();
    let (rect, response) = ui.allocate_exact_size(area, Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_gray(24));
    let shown = state.render.shown();
    let (w, h) = match texture {
        Some(t) => (t.size()[0] as u32, t.size()[1] as u32),
        None => shown.size,
    };
    let img_rect = fit_rect(rect, w as f32 / h.max(1) as f32);
    match texture {
        Some(t) => {
            let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
            painter.image(t.id(), img_rect, uv, Color32::WHITE);
        }
        None => {
            let msg = empty_message(state);
            let font = egui::FontId::proportional(16.0);
            painter.text(rect.center(), egui::Align2::CENTER_CENTER, msg, font, Color32::GRAY);
        }
    }
    camera_input(ui, state, &response, img_rect, &mut out);
    if state.view == View::Split {
        split_handle(ui, state, img_rect, &mut out);
    }
    let camera = state.camera();
    if state.display.show_photons
        && let Some(pm) = &state.render.latest
    {
        draw_photons(
            &painter,
            img_rect,
            &camera,
            &pm.sample,
            state.display.photon_points,
            state.display.photons_by_flux,
        );
    }
    if state.display.probe {
        if let Some(pos) = response.hover_pos() {
            let film = to_film(pos, img_rect, shown.size);
            if state.probe.as_ref().is_none_or(|p| p.0 != film) {
                out.push(Command::Probe(film));
            }
        }
        if let Some((_, p)) = &state.probe {
            draw_probe(&painter, img_rect, &camera, p);
        }
    }
    (area, out)
}

/// Why the image area is empty: never a black screen without a reason.
fn empty_message(state: &ViewerState) -> String {
    if let Err(e) = state.settings_problem() {
        return format!("Not rendering: {e}");
    }
    if state.scene.scene.lights.is_empty() {
        return "This scene has no lights: the image is black".into();
    }
    if state.render.shown().passes > 0 {
        "This view needs the photon mapper".into()
    } else if let Some(path) = &state.loading {
        let name = path
            .file_name()
            .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into());
        format!("Loading {name}…")
    } else {
        "Rendering the first pass…".into()
    }
}

fn message_line(ui: &mut egui::Ui, state: &ViewerState, out: &mut Vec<Command>) {
    if let Some(e) = &state.error {
        ui.horizontal(|ui| {
            if ui.button("Dismiss").clicked() {
                out.push(Command::DismissError);
            }
            let text = egui::RichText::new(format!("Error: {e}")).color(colour(palette::ERROR));
            ui.add(egui::Label::new(text).wrap());
        });
    } else if let Some(n) = &state.notice {
        ui.weak(n.as_str());
    }
}

fn camera_input(ui: &egui::Ui, state: &ViewerState, response: &egui::Response, img_rect: Rect, out: &mut Vec<Command>) {
    let h = img_rect.height().max(1.0);
    let mut orbit = state.orbit;
    if response.dragged_by(egui::PointerButton::Primary) {
        let d = response.drag_delta();
        orbit.orbit(-d.x / h * 3.0, d.y / h * 3.0);
    }
    if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
        let d = response.drag_delta();
        orbit.pan(d.x / h, d.y / h);
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            orbit.zoom((-scroll * 0.002).exp());
        }
        if !ui.ctx().egui_wants_keyboard_input() {
            let (dt, keys) = ui.input(|i| {
                let k = |key| i.key_down(key) as i32 as f32;
                (
                    i.stable_dt.min(0.1),
                    [
                        k(egui::Key::W) - k(egui::Key::S),
                        k(egui::Key::D) - k(egui::Key::A),
                        k(egui::Key::E) - k(egui::Key::Q),
                    ],
                )
            });
            if keys != [0.0; 3] {
                let speed = 0.5 * dt;
                orbit.fly(keys[0] * speed, keys[1] * speed, keys[2] * speed);
                ui.ctx().request_repaint();
            }
        }
    }
    if orbit != state.orbit {
        out.push(Command::SetCamera(orbit));
    }
}

fn split_handle(ui: &egui::Ui, state: &ViewerState, img_rect: Rect, out: &mut Vec<Command>) {
    let x = img_rect.left() + state.display.split * img_rect.width();
    let handle = Rect::from_x_y_ranges(x - 6.0..=x + 6.0, img_rect.y_range());
    let r = ui.interact(handle, ui.scope_id().with("split"), Sense::drag());
    if r.dragged()
        && let Some(p) = r.interact_pointer_pos()
    {
        let mut display = state.display;
        display.split = ((p.x - img_rect.left()) / img_rect.width().max(1.0)).clamp(0.0, 1.0);
        out.push(Command::SetDisplay(display));
    }
    let painter = ui.painter_at(img_rect);
    painter.line_segment(
        [Pos2::new(x, img_rect.top()), Pos2::new(x, img_rect.bottom())],
        Stroke::new(2.0, Color32::WHITE),
    );
    let font = egui::FontId::proportional(13.0);
    let top = img_rect.top() + 8.0;
    let caustic = colour(palette::CAUSTIC);
    painter.text(
        Pos2::new(x - 8.0, top),
        egui::Align2::RIGHT_TOP,
        "caustic",
        font.clone(),
        caustic,
    );
    let global = colour(palette::GLOBAL);
    painter.text(Pos2::new(x + 8.0, top), egui::Align2::LEFT_TOP, "global", font, global);
    r.on_hover_cursor(egui::CursorIcon::ResizeHorizontal);
}

/// The largest rect of aspect `aspect` centred in `outer`.
pub fn fit_rect(outer: Rect, aspect: f32) -> Rect {
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let (w, h) = (outer.width(), outer.height());
    let size = if w / h.max(1.0) > aspect {
        EVec2::new(h * aspect, h)
    } else {
        EVec2::new(w, w / aspect)
    };
    Rect::from_center_size(outer.center(), size)
}

/// Screen position → render film position.
pub fn to_film(pos: Pos2, img_rect: Rect, size: (u32, u32)) -> Vec2 {
    let u = ((pos.x - img_rect.left()) / img_rect.width().max(1.0)).clamp(0.0, 0.9999);
    let v = ((pos.y - img_rect.top()) / img_rect.height().max(1.0)).clamp(0.0, 0.9999);
    // Pixel centres, so the same hover gives the same probe.
    Vec2::new((u * size.0 as f32).floor() + 0.5, (v * size.1 as f32).floor() + 0.5)
}

fn to_screen(camera: &Camera, img_rect: Rect, p: Vec3) -> Option<Pos2> {
    let size = Vec2::new(img_rect.width(), img_rect.height());
    project(camera, size, p).map(|q| Pos2::new(img_rect.left() + q.x, img_rect.top() + q.y))
}

fn draw_photons(
    painter: &egui::Painter,
    img_rect: Rect,
    camera: &Camera,
    sample: &PhotonSample,
    max: usize,
    by_flux: bool,
) {
    let mut mesh = egui::Mesh::default();
    for (points, base) in [(&sample.global, palette::GLOBAL), (&sample.caustic, palette::CAUSTIC)] {
        let step = points.len().div_ceil(max.max(1)).max(1);
        let max_lum = points.iter().map(|p| photonmap::luminance(p.1)).fold(0.0f32, f32::max);
        for (p, flux) in points.iter().step_by(step) {
            let Some(q) = to_screen(camera, img_rect, *p).filter(|q| img_rect.contains(*q)) else {
                continue;
            };
            let c = if by_flux { flux_colour(*flux, max_lum) } else { base };
            mesh.add_colored_rect(Rect::from_center_size(q, EVec2::splat(2.0)), colour(c));
        }
    }
    painter.add(egui::Shape::mesh(mesh));
}

fn draw_probe(painter: &egui::Painter, img_rect: Rect, camera: &Camera, p: &Probe) {
    for (m, c) in [(&p.global, palette::GLOBAL), (&p.caustic, palette::CAUSTIC)] {
        for ph in &m.photons {
            if let Some(q) = to_screen(camera, img_rect, ph.position) {
                painter.circle_filled(q, 2.0, colour(c));
            }
        }
        let outline: Vec<Pos2> = disc_outline(p.point, p.normal, m.radius, 48)
            .into_iter()
            .filter_map(|v| to_screen(camera, img_rect, v))
            .collect();
        if outline.len() > 2 {
            painter.add(egui::Shape::line(outline, Stroke::new(1.5, colour(c))));
        }
    }
    if let Some(q) = to_screen(camera, img_rect, p.point) {
        painter.circle_stroke(q, 3.0, Stroke::new(1.0, Color32::WHITE));
        let text = format!(
            "global: {} photons, r {:.4}\ncaustic: {} photons, r {:.4}",
            p.global.photons.len(),
            p.global.radius,
            p.caustic.photons.len(),
            p.caustic.radius
        );
        // Label on the side of the point with more room.
        let (offset, align) = if q.x < img_rect.center().x {
            (EVec2::new(12.0, 12.0), egui::Align2::LEFT_TOP)
        } else {
            (EVec2::new(-12.0, 12.0), egui::Align2::RIGHT_TOP)
        };
        painter.text(q + offset, align, text, egui::FontId::monospace(12.0), Color32::WHITE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_positions_are_pixel_centres_inside_the_image() {
        let r = Rect::from_min_size(Pos2::new(10.0, 20.0), EVec2::new(200.0, 100.0));
        assert_eq!(to_film(Pos2::new(10.0, 20.0), r, (20, 10)), Vec2::new(0.5, 0.5));
        assert_eq!(to_film(Pos2::new(500.0, 500.0), r, (20, 10)), Vec2::new(19.5, 9.5));
        let f = fit_rect(Rect::from_min_size(Pos2::ZERO, EVec2::new(400.0, 100.0)), 2.0);
        assert_eq!(f.size(), EVec2::new(200.0, 100.0));
        assert!(fit_rect(r, f32::NAN).is_positive());
    }
}
