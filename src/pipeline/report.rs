//! The `report` goal: one self-contained HTML page and a JSON summary of every stage.

use super::cache::Cached;
use super::plan::StageId;
use super::run::Runner;
use super::stages::{
    COMPENSATION_SVG, LAYER_PREVIEW, Outputs, REPORT_HTML, ReportResult, THERMAL_SVG,
};
use crate::error::Result;
use crate::report::html::{Block, Page, Section};
use serde_json::Value;

/// Formats a JSON number (or anything) for a table cell.
fn cell(v: Option<&Value>, digits: usize) -> String {
    match v {
        Some(Value::Number(n)) => n
            .as_f64()
            .map_or_else(|| n.to_string(), |f| format!("{f:.digits$}")),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Bool(b)) => b.to_string(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|x| cell(Some(x), digits))
            .collect::<Vec<_>>()
            .join(" × "),
        Some(Value::Null) | None => "—".into(),
        Some(other) => other.to_string(),
    }
}

/// A small number in scientific notation.
fn sci(v: Option<&Value>) -> String {
    match v.and_then(|x| x.as_f64()) {
        Some(f) => format!("{f:.3e}"),
        None => "—".into(),
    }
}

fn kv(pairs: &[(&str, String)]) -> Block {
    Block::KeyValues(
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
    )
}

fn read_svg(dir: &std::path::Path, name: &str) -> Option<String> {
    std::fs::read_to_string(dir.join(name)).ok()
}

pub fn report_stage(runner: &mut Runner<'_>, out: &Outputs) -> Result<Cached<ReportResult>> {
    let scene = runner.scene;
    let hashes: Vec<(&str, String)> = [
        ("shape", out.shape.as_ref().map(|c| c.hash.clone())),
        ("slice", out.slice.as_ref().map(|c| c.hash.clone())),
        ("thermal", out.thermal.as_ref().map(|c| c.hash.clone())),
        (
            "compensate",
            out.compensate.as_ref().map(|c| c.hash.clone()),
        ),
        ("sinter", out.sinter.as_ref().map(|c| c.hash.clone())),
        ("pack", out.pack.as_ref().map(|c| c.hash.clone())),
        ("verdict", out.verdict.as_ref().map(|c| c.hash.clone())),
        ("flow", out.flow.as_ref().map(|c| c.hash.clone())),
    ]
    .into_iter()
    .filter_map(|(k, v)| v.map(|v| (k, v)))
    .collect();
    let preset = super::presets::Preset::of(scene.fidelity);
    let key = (&hashes, preset.trade, &scene.origin);
    let done = runner.stage(StageId::Report, &key, |dir| {
        let mut sections = Vec::new();
        let mut overview = Section::new("Run").push(Block::Paragraph(format!(
            "Scene: {}. Goals: {}. Fidelity: {}.",
            scene.origin,
            scene.goals.iter().map(|g| g.name()).collect::<Vec<_>>().join(", "),
            preset.trade
        )));
        if let Some(v) = &out.verdict {
            let vd = &v.value.verdict;
            overview = overview.push(Block::Callout {
                text: format!(
                    "Verdict: {} — expected share of particles broken at the design load of {} kPa: {} (allowed {}); safety factor {} (load at which 0.1 % break: {} kPa; 1 %: {} kPa). Strength model: {}.",
                    if v.value.pass { "PASS" } else { "FAIL" },
                    cell(vd.get("design_load_kpa"), 0),
                    sci(vd.get("broken_fraction")),
                    cell(vd.get("allowed_broken_fraction"), 4),
                    cell(vd.get("safety_factor"), 2),
                    cell(vd.get("load_at_0p1pct_broken_kpa"), 0),
                    cell(vd.get("load_at_1pct_broken_kpa"), 0),
                    cell(vd.get("strength_model"), 0)
                ),
                good: v.value.pass,
            });
        }
        sections.push(overview);

        if let Some(s) = &out.shape {
            let r = &s.value.record;
            let mut sec = Section::new("Part").push(kv(&[
                ("kind", cell(r.get("kind"), 0)),
                ("capsule AR (L/dp)", cell(r.get("ar"), 3)),
                ("capsule diameter dp, mm", cell(r.get("dp_mm"), 3)),
                ("edge, mm", cell(r.get("edge_mm"), 2)),
                ("volume, mm³", format!("{:.2}", s.value.volume_mm3)),
                ("surface, mm²", cell(r.get("surface_mm2"), 2)),
                ("sphericity Ψ", cell(r.get("sphericity"), 4)),
                ("convexity Ω", cell(r.get("convexity"), 4)),
                ("bounding box, mm", cell(Some(&serde_json::json!(s.value.bbox_mm)), 2)),
                ("print direction (part frame)", cell(Some(&serde_json::json!(s.value.pd)), 3)),
                ("pose", cell(r.get("pose"), 0)),
                ("mesh triangles (watertight)", s.value.triangles.to_string()),
            ]));
            if s.value.shape.is_none() {
                sec = sec.push(Block::Paragraph("The part is an STL file: its record is the slicer's mesh check.".into()));
            }
            sections.push(sec);
        }
        if let Some(sl) = &out.slice {
            let st = &sl.value.stats;
            let hollow = st.per_layer.iter().filter(|l| !l.infill_placed).count();
            let mut sec = Section::new("Print (G-code)").push(kv(&[
                ("layers", format!("{} of {} mm ({} without infill)", st.layers, st.layer_height_mm, hollow)),
                ("bead width, mm", format!("{}", st.extrusion_width_mm)),
                ("infill density", format!("{:.0} %", st.infill_density * 100.0)),
                ("perimeter / infill / travel, mm", format!("{:.0} / {:.0} / {:.0}", st.perimeter_mm, st.infill_mm, st.travel_mm)),
                ("filament, mm", format!("{:.1}", st.filament_mm)),
                ("extruded volume, mm³", format!("{:.1} (solid fraction {:.3})", st.extruded_volume_mm3, st.solid_fraction)),
                ("islands", format!("{} infilled, {} hollow", st.infilled_islands, st.hollow_islands)),
                ("estimated print time", format!("{:.1} min", st.print_time_s / 60.0)),
            ]));
            let rows = st.wall_thickness.iter().map(|w| vec![format!("{:.2}", w.thickness_mm), format!("{:.1} %", 100.0 * w.volume_fraction), if w.infilled { "infilled".into() } else { "hollow".into() }]).collect();
            sec = sec.push(Block::Table { header: vec!["wall thickness, mm".into(), "share of material".into(), "region".into()], rows });
            if let Some(svg) = read_svg(&sl.dir, LAYER_PREVIEW) {
                sec = sec.push(Block::Figure { svg, caption: "Layer preview: perimeters (red) and infill (blue), bead width to scale.".into() });
            }
            sections.push(sec);
        }
        if let Some(t) = &out.thermal {
            let v = &t.value;
            let s = v.summary.as_ref();
            let g = |k: &str, d: usize| cell(s.and_then(|s| s.get(k)), d);
            let mut sec = Section::new("Furnace: debinding and sintering").push(kv(&[
                ("program", v.program.clone()),
                ("part", v.part.clone()),
                ("powder bed", v.powder_bed.to_string()),
                ("shrinkage model", v.shrinkage_model.clone()),
                ("strains", v.local.model.clone()),
                ("models run", v.models.join("; ")),
                ("mass loss after partial debinding, %", g("mass_loss_partial_debind_pct", 2)),
                ("total mass loss, %", g("mass_loss_total_pct", 2)),
                ("peak mass-loss rate, %/min", g("peak_mass_loss_rate_pct_per_min", 4)),
                ("defect risk", format!("{} (index {}, volume-weighted over the wall classes)", g("defect_risk", 0), g("defect_risk_index", 2))),
                ("linear shrinkage LD (layer-plane box), %", format!("{:.2} ± {:.2}", v.shrinkage.ld_pct, v.shrinkage.ld_sd_pct)),
                ("linear shrinkage PD (box along the build axis), %", format!("{:.2} ± {:.2}", v.shrinkage.pd_pct, v.shrinkage.pd_sd_pct)),
                ("distortion no uniform scale removes, mm", v.residual_distortion_mm.map_or("—".into(), |d| format!("{d:.3}"))),
            ]));
            let rows = v.local.dimensions.iter().map(|d| vec![d.name.clone(), format!("{:.3}", d.printed_mm), format!("{:.3}", d.sintered_mm), format!("{:.2} ± {:.2}", d.shrinkage_pct, d.sd_pct)]).collect();
            sec = sec.push(Block::Table { header: vec!["dimension (as printed at nominal size)".into(), "printed, mm".into(), "sintered, mm".into(), "shrinkage, %".into()], rows });
            if !v.local.capsules.is_empty() {
                let rows = v.local.capsules.iter().map(|c| vec![format!("{}", c.index + 1), format!("{:.1}", c.angle_to_pd_deg), format!("{:.3}", c.printed_axis_mm), format!("{:.3}", c.sintered_axis_mm), format!("{:.2} ± {:.2}", c.shrinkage_pct, c.sd_pct)]).collect();
                sec = sec.push(Block::Table { header: vec!["capsule".into(), "angle to PD, °".into(), "axis printed, mm".into(), "axis sintered, mm".into(), "shrinkage, %".into()], rows });
            }
            if let Some(svg) = read_svg(&t.dir, THERMAL_SVG) {
                sec = sec.push(Block::Figure { svg, caption: "Furnace temperature, mass and shrinkage over the program.".into() });
            }
            sections.push(sec);
        }
        if let Some(c) = &out.compensate {
            let r = &c.value.report;
            let mut sec = Section::new("Compensation").push(kv(&[
                ("mode", format!("{} (residual distortion {:.3} mm; affine scaling alone leaves {:.3} mm)", c.value.mode.name(), c.value.residual_distortion_mm, c.value.residual_distortion_affine_mm)),
                ("pre-distortion rounds (residual after each, mm)", cell(r.pointer("/predistortion/residual_history_mm"), 4)),
                ("scale in the layer plane (LD)", format!("{:.5}", c.value.scale_ld)),
                ("scale along PD", format!("{:.5}", c.value.scale_pd)),
                ("scale bands (±1 SD of shrinkage)", format!("LD {} · PD {}", cell(r.get("scale_ld_band"), 4), cell(r.get("scale_pd_band"), 4))),
                ("nominal bbox, mm", cell(r.get("nominal_bbox_mm"), 3)),
                ("compensated (printed) bbox, mm", cell(r.get("compensated_bbox_mm"), 3)),
                ("predicted sintered bbox of the compensated print, mm", cell(r.get("predicted_sintered_bbox_mm"), 3)),
                ("predicted sintered bbox without compensation, mm", cell(r.get("uncompensated_sintered_bbox_mm"), 3)),
                ("output watertight / folded triangles", format!("{} / {}", cell(r.get("watertight"), 0), cell(r.get("inverted_triangles"), 0))),
            ]));
            if let Some(svg) = read_svg(&c.dir, COMPENSATION_SVG) {
                sec = sec.push(Block::Figure { svg, caption: "Predicted sintered part against the nominal one (grey): top row the compensated print, bottom row the part printed at nominal size; colour = signed deviation from the nominal surface (red outside, blue inside), after a best-fit rigid alignment for the compensated print.".into() });
            }
            sections.push(sec);
        }
        if let (Some(sn), Some(p)) = (&out.sinter, &out.pack) {
            let s = &sn.value.sintered;
            let st = &p.value.packing.stats;
            sections.push(Section::new("Packing").push(kv(&[
                ("body", if sn.value.compensated { "compensated print: sintered at nominal size".into() } else { format!("uncompensated print: shrunk LD ×{:.4}, PD ×{:.4}", s.scale.scale_ld, s.scale.scale_pd) }),
                ("capsule approximation error", format!("volume {:.1e}, surface {:.1e}", s.volume_rel_error, s.surface_rel_error)),
                ("scene", format!("{} ({} preset)", p.value.packing.scene.kind().name(), p.value.preset.fidelity.name())),
                ("bodies", st.bodies.to_string()),
                ("porosity", format!("{:.4}", st.porosity)),
                ("steps / simulated time", format!("{} / {:.3} s (dt {:.2e} s)", st.steps, st.simulated_s, st.dt_s)),
                ("largest overlap", format!("{:.4} dp", st.max_overlap_dp)),
                ("DEM wall time", format!("{:.1} s ({:.2e} body-steps/s)", st.wall_s, st.body_steps_per_s)),
                ("stop", st.stop_reason.clone()),
            ])));
        }
        if let Some(v) = &out.verdict {
            let a = &v.value.analysis;
            let vd = &v.value.verdict;
            let het = vd.get("heterogeneity");
            let hv = |k: &str, d: usize| cell(het.and_then(|h| h.get(k)), d);
            let mat = vd.get("material");
            let mv = |k: &str, d: usize| cell(mat.and_then(|h| h.get(k)), d);
            let mut sec = Section::new("Strength verdict: local stress and Weibull failure")
                .push(kv(&[
                    ("design load, kPa", cell(vd.get("design_load_kpa"), 1)),
                    ("load model", cell(vd.get("load_model"), 0)),
                    ("strength model", cell(vd.get("strength_model"), 0)),
                    ("expected broken share at the design load", format!("{} (allowed {})", sci(vd.get("broken_fraction")), cell(vd.get("allowed_broken_fraction"), 4))),
                    ("load at 0.1 % / 1 % broken, kPa", format!("{} / {}", cell(vd.get("load_at_0p1pct_broken_kpa"), 0), cell(vd.get("load_at_1pct_broken_kpa"), 0))),
                    ("safety factor (0.1 % load / design load)", cell(vd.get("safety_factor"), 2)),
                    ("Weibull: m, σ0 (MPa), V0 (mm³)", format!("{}, {}, {}", mv("weibull_modulus", 1), mv("sigma0_mpa", 1), mv("v0_mm3", 2))),
                    ("strength source", cell(vd.get("strength_source"), 0)),
                    ("particles judged (region)", format!("{} ({}), {} without contacts", cell(vd.get("particles_analysed"), 0), cell(vd.get("stress_region"), 0), cell(vd.get("particles_without_contacts"), 0))),
                    ("Hertz check: largest contact pressure / ring tension, MPa (reported, not judged)", format!("{} / {}", cell(vd.get("max_contact_pressure_mpa"), 0), cell(vd.get("max_contact_ring_stress_mpa"), 0))),
                    ("load imbalance removed by inertia relief: largest / median", format!("{} / {}", cell(vd.get("max_imbalance"), 3), cell(vd.get("median_imbalance"), 3))),
                    ("strength stage time: fast pass / FE pass, s", format!("{} / {}", cell(vd.get("strength_fast_wall_s"), 2), cell(vd.get("strength_fe_wall_s"), 2))),
                ]));
            let rows: Vec<Vec<String>> = vd
                .get("worst_particles")
                .and_then(|w| w.as_array())
                .map(|w| {
                    w.iter()
                        .map(|p| {
                            vec![
                                cell(p.get("body"), 0),
                                cell(p.get("shape"), 0),
                                cell(p.get("peak_tensile_stress_mpa"), 1),
                                cell(p.get("averaged_stress_mpa"), 2),
                                cell(p.get("peak_to_averaged"), 0),
                                sci(p.get("failure_probability")),
                                format!("{} (capsule {}, {:.0} % along)", cell(p.get("peak_region"), 0), cell(p.get("peak_capsule"), 0), p.get("peak_axis_fraction").and_then(|x| x.as_f64()).unwrap_or(f64::NAN) * 100.0),
                                cell(p.get("model"), 0),
                            ]
                        })
                        .collect()
                })
                .unwrap_or_default();
            sec = sec.push(Block::Table {
                header: ["body", "shape", "peak tensile stress, MPa", "averaged stress, MPa", "peak / averaged", "failure probability", "where", "model"].map(String::from).to_vec(),
                rows,
            });
            sec = sec
                .push(kv(&[
                    ("heterogeneity (not the verdict)", hv("label", 0)),
                    ("interior porosity", cell(a.get("porosity_interior"), 4)),
                    ("coordination number", cell(a.get("coordination"), 2)),
                    ("P(f) type", cell(a.pointer("/forces/dist_type"), 0)),
                    ("tail exponent k (95 % CI)", format!("{} [{}]", cell(a.pointer("/forces/k_tail"), 3), cell(a.pointer("/forces/k_tail_ci"), 3))),
                    ("stress ratio i = I1/<I1>: max / 99.9 %", format!("{} / {}", hv("max_stress_ratio", 2), hv("q999_stress_ratio", 2))),
                    ("averaged particle stress at the design load: mean / 99.9 % / max, MPa", format!("{} / {} / {}", hv("stress_mean_mpa", 2), hv("stress_q999_mpa", 2), hv("stress_max_mpa", 2))),
                    ("permeability (Carman–Kozeny), m²", cell(a.get("permeability_m2"), 10)),
                    ("tortuosity", cell(a.get("tortuosity"), 3)),
                ]))
                .push(Block::Paragraph(format!("Assumption: {}.", cell(vd.get("assumption"), 0))));
            for f in &v.value.figures {
                if let Some(svg) = read_svg(&v.dir, f) {
                    sec = sec.push(Block::Figure { svg, caption: f.trim_end_matches(".svg").replace('_', " ") });
                }
            }
            sections.push(sec);
        }
        if let Some(f) = &out.flow {
            sections.push(flow_section(&f.value, &f.dir));
        }
        let page = Page {
            title: "aggfab report".into(),
            subtitle: format!("{} — from design to verdict", scene.origin),
            sections,
        };
        let names = page.sections.iter().map(|s| s.heading.clone()).collect();
        crate::output::write_bytes_atomic(&dir.join(REPORT_HTML), &[], page.render().as_bytes())?;
        Ok(ReportResult { sections: names })
    })?;
    runner.publish("report", &done.dir.join(REPORT_HTML), REPORT_HTML)?;
    runner.figures(
        StageId::Report,
        serde_json::json!({ "sections": done.value.sections }),
    );
    Ok(done)
}

/// The flow section: k against Carman–Kozeny in one line, the figures, the velocity slice.
fn flow_section(f: &super::stages::FlowStageResult, dir: &std::path::Path) -> Section {
    let r = &f.result;
    let mut sec = Section::new("Flow through the packing");
    if let (Some(k), Some(ratio)) = (r.permeability_m2, r.carman_kozeny_ratio) {
        sec = sec.push(Block::Paragraph(format!(
            "Permeability k = {k:.3e} m² ({:.1} darcy) by lattice Boltzmann against {:.3e} m² by Carman–Kozeny at the same porosity and sphericity (Ψ {:.3}, d_eq {:.2} mm): ratio {ratio:.2}.",
            r.permeability_darcy.unwrap_or(f64::NAN),
            r.permeability_carman_kozeny_m2,
            r.sphericity,
            r.equivalent_diameter_mm
        )));
    }
    let run = r.flow.as_ref();
    sec = sec.push(kv(&[
        ("section", r.section.description.clone()),
        ("note", r.section.note.clone().unwrap_or_else(|| "—".into())),
        ("cells", format!("{} of {:.3} mm ({:.1} per smallest capsule diameter), {} fluid nodes", r.grid.dims.map(|d| d.to_string()).join(" × "), r.dx_mm, r.grid.cells_per_dp, r.fluid_nodes)),
        ("porosity (voxels / capsules)", format!("{:.4} / {:.4}", r.porosity, r.porosity_reference)),
        ("tortuosity: study's paths (± SD, paths)", format!("{:.3} ± {:.3} ({} paths)", r.tortuosity_geometric, r.paths.sd, r.paths.paths)),
        ("tortuosity: shortest pore path / hydraulic <|u|>/<u_z>", format!("{:.3} / {}", r.tortuosity_shortest, r.tortuosity_hydraulic.map_or("—".into(), |t| format!("{t:.3}")))),
        ("tortuosity correlation 1 − 1.5 ln ε (SPEC §4b)", format!("{:.3}", r.tortuosity_correlation)),
        ("pressure drop at the study's velocity", run.map_or("—".into(), |f| format!("{:.3} Pa over {:.1} mm at {:.1} mm/s (Re {:.2} on d_eq)", f.pressure_drop_pa, r.section.height_mm, f.superficial_velocity_m_s * 1e3, f.reynolds_particle))),
        ("solver", run.map_or("—".into(), |f| format!("{} {} (Λ {:.4}), {} iterations to a flux residual {:.1e} < {:.0e}, {:.1} MLUPS on {} threads", f.run.solver, f.run.collision.name(), f.run.magic, f.run.iterations, f.run.residual, f.run.tolerance, f.run.mlups, f.run.threads))),
        ("flow wall time", format!("{:.1} s", r.wall_s)),
    ]));
    if let Some(svg) = f.slice_svg.as_deref().and_then(|n| read_svg(dir, n)) {
        sec = sec.push(Block::Figure {
            svg,
            caption: "Velocity magnitude on the section's mid-plane (flow along +z).".into(),
        });
    }
    sec
}
