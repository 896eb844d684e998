//! The menu bar: files, views, pause, camera reset.

use crate::command::Command;
use crate::state::ViewerState;
use crate::view::View;
use eframe::egui;
use photonmap::progress::LoadProgress;

fn pick_scene() -> Option<std::path::PathBuf> {
    rfd::FileDialog::new()
        .add_filter("glTF scene", &["gltf", "glb"])
        .pick_file()
}

fn file_menu(ui: &mut egui::Ui, state: &ViewerState, out: &mut Vec<Command>) {
    if ui.button("Open scene…").clicked() {
        out.extend(pick_scene().map(Command::OpenScene));
        ui.close();
    }
    ui.menu_button("Open recent", |ui| {
        if state.recent.is_empty() {
            ui.label("No recent files");
        }
        for p in &state.recent {
            if ui.button(p.display().to_string()).clicked() {
                out.push(Command::OpenScene(p.clone()));
                ui.close();
            }
        }
    });
    if ui.button("Default scene").clicked() {
        out.push(Command::OpenDefaultScene);
        ui.close();
    }
    ui.separator();
    if ui.button("Open environment…").clicked() {
        let p = rfd::FileDialog::new()
            .add_filter("Environment map (equirectangular)", &["hdr", "exr"])
            .pick_file();
        out.extend(p.map(Command::environment_map));
        ui.close();
    }
    if ui.button("Sun and sky").clicked() {
        out.push(Command::SetEnvironment(photonmap::scene::EnvironmentChoice::Sky(
            photonmap::scene::Sky::default(),
        )));
        ui.close();
    }
    if ui.button("No environment").clicked() {
        out.push(Command::SetEnvironment(photonmap::scene::EnvironmentChoice::Off));
        ui.close();
    }
    ui.separator();
    if ui.button("Load reference (EXR)…").clicked() {
        let p = rfd::FileDialog::new()
            .add_filter("Reference image", &["exr", "png"])
            .pick_file();
        out.extend(p.map(Command::LoadReference));
        ui.close();
    }
    if ui.button("Save image…").clicked() {
        let p = rfd::FileDialog::new()
            .add_filter("PNG (as displayed)", &["png"])
            .add_filter("OpenEXR (linear)", &["exr"])
            .set_file_name("photonmap.png")
            .save_file();
        out.extend(p.map(Command::SaveImage));
        ui.close();
    }
    if ui.button("Copy command line").clicked() {
        out.push(Command::CopyCommandLine);
        ui.close();
    }
    ui.separator();
    if ui.button("Quit").clicked() {
        out.push(Command::Quit);
    }
}

/// The menu bar; `loading`: a scene loading, shown as a progress bar.
pub fn show(ui: &mut egui::Ui, state: &ViewerState, loading: Option<&LoadProgress>) -> Vec<Command> {
    let mut out = Vec::new();
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu(ui, state, &mut out));
        ui.menu_button("View", |ui| {
            for v in View::ALL {
                let r = ui.radio(state.view == v, v.label()).on_hover_text(v.tooltip());
                if r.clicked() {
                    out.push(Command::SetView(v));
                }
            }
        });
        ui.separator();
        let label = if state.paused { "Resume" } else { "Pause" };
        if ui
            .button(label)
            .on_hover_text("Stop or continue refining the image")
            .clicked()
        {
            out.push(Command::SetPaused(!state.paused));
        }
        if ui
            .button("Reset camera")
            .on_hover_text("Back to the scene's own camera")
            .clicked()
        {
            out.push(Command::SetCamera(state.scene.home()));
        }
        if let Some(progress) = loading {
            ui.spinner();
            ui.add(
                egui::ProgressBar::new(progress.fraction())
                    .desired_width(220.0)
                    .text(format!("Loading: {}", progress.describe())),
            );
        }
        ui.separator();
        ui.weak(state.scene.name());
    });
    out
}
