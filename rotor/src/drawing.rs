//! The rotor's layout for charts and reports: the shaft sections, every disc, every bearing and the MRSFD at their
//! axial positions, drawn as a geometry chart (`rotor_geometry.png`) and as station markers over shape plots.

use crate::spec::{Bearing, RotorSpec};
use plots::{Chart, Legend, Mark, Series};

/// Palette indices of the stations, the same on every chart.
pub const BEARING_COLOR: usize = 0;
pub const DISC_COLOR: usize = 2;
pub const DAMPER_COLOR: usize = 3;

/// One disc as the charts draw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscStation {
    pub node: usize,
    pub outer_diameter_m: f64,
    pub thickness_m: f64,
    pub mass_kg: f64,
}

/// Where everything sits along the shaft (1-based nodes, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct RotorLayout {
    pub node_z_m: Vec<f64>,
    /// `(z_start_m, z_end_m, diameter_m)` of each shaft section (consecutive elements of one diameter merged).
    pub sections: Vec<(f64, f64, f64)>,
    /// Every disc of the rig, in the order of the rig file.
    pub discs: Vec<DiscStation>,
    /// Every bearing with its own coefficients, in the order of the rig file.
    pub bearings: Vec<Bearing>,
    pub damper_node: usize,
    pub damper_length_m: f64,
    pub damper_radius_m: f64,
    pub damper_clearance_m: f64,
    /// Field-off viscosity of the MR fluid, Pa s (the damper's linearised damping at 0 A).
    pub damper_mu_f_pa_s: f64,
    pub unbalance_node: usize,
    pub unbalance_kg_m: f64,
    pub operating_rpm: f64,
    pub shaft_length_m: f64,
    pub rotor_mass_kg: f64,
}

impl RotorLayout {
    pub fn of(spec: &RotorSpec) -> RotorLayout {
        let le = spec.element_length_m();
        let n_nodes = spec.n_nodes();
        let node_z_m: Vec<f64> = (0..n_nodes).map(|i| i as f64 * le).collect();
        let mut sections: Vec<(f64, f64, f64)> = Vec::new();
        for e in 1..=spec.shaft.n_elements {
            let d = spec.element_diameter_m(e).unwrap_or(f64::NAN);
            let (z0, z1) = ((e - 1) as f64 * le, e as f64 * le);
            match sections.last_mut() {
                Some(last) if last.2 == d => last.1 = z1,
                _ => sections.push((z0, z1, d)),
            }
        }
        let discs = spec
            .all_discs()
            .iter()
            .map(|d| DiscStation {
                node: d.node,
                outer_diameter_m: d.outer_diameter_m,
                thickness_m: d.thickness_m,
                mass_kg: spec.disc_properties_of(d).map_or(f64::NAN, |p| p.0),
            })
            .collect();
        RotorLayout {
            node_z_m,
            sections,
            discs,
            bearings: spec.bearings.each(),
            damper_node: spec.sfd.node,
            damper_length_m: spec.sfd.length_m,
            damper_radius_m: spec.sfd.radius_m,
            damper_clearance_m: spec.sfd.clearance_m,
            damper_mu_f_pa_s: spec.sfd.mu_f_pa_s,
            unbalance_node: spec.unbalance.node,
            unbalance_kg_m: spec.unbalance.mass_radius_kg_m,
            operating_rpm: spec.operation.speed_rpm,
            shaft_length_m: spec.shaft.length_m,
            rotor_mass_kg: spec.rotor_mass_kg(),
        }
    }

    /// Axial position of a node (1-based), mm.
    pub fn z_mm(&self, node: usize) -> f64 {
        node.checked_sub(1).and_then(|i| self.node_z_m.get(i)).map_or(f64::NAN, |z| z * 1e3)
    }

    /// Node positions in mm (index = node - 1).
    pub fn nodes_z_mm(&self) -> Vec<f64> {
        self.node_z_m.iter().map(|z| z * 1e3).collect()
    }

    /// Shaft diameter at a node, the larger adjacent section, m.
    fn shaft_diameter_at_m(&self, z_m: f64) -> f64 {
        self.sections.iter().filter(|s| s.0 - 1e-12 <= z_m && z_m <= s.1 + 1e-12).map(|s| s.2).fold(f64::NAN, f64::max)
    }

    /// Short label of disc `i` (0-based): "disc" when the rig has one, "D1", "D2", ... when it has several.
    fn disc_label(&self, i: usize) -> String {
        if self.discs.len() == 1 {
            "disc".into()
        } else {
            format!("D{}", i + 1)
        }
    }

    /// The stations (bearings, discs, damper) as `(node, short label, palette index)`.
    pub fn stations(&self) -> Vec<(usize, String, usize)> {
        let mut v: Vec<(usize, String, usize)> =
            self.bearings.iter().enumerate().map(|(i, b)| (b.node, format!("B{}", i + 1), BEARING_COLOR)).collect();
        v.extend(self.discs.iter().enumerate().map(|(i, d)| (d.node, self.disc_label(i), DISC_COLOR)));
        v.push((self.damper_node, "MRSFD".into(), DAMPER_COLOR));
        v
    }

    /// Dashed vertical lines at the stations, labelled, for charts against the axial position in mm. Stations
    /// closer than 8 % of the shaft length share one label (on the first), so that labels do not overprint.
    pub fn station_marks(&self) -> Vec<Mark> {
        let mut st = self.stations();
        st.sort_by(|a, b| self.z_mm(a.0).total_cmp(&self.z_mm(b.0)));
        let near = 0.08 * self.shaft_length_m * 1e3;
        let mut marks: Vec<Mark> = Vec::with_capacity(st.len());
        let mut last: Option<(usize, f64)> = None;
        for (n, label, c) in st {
            let z = self.z_mm(n);
            match last {
                Some((i, z0)) if z - z0 < near => {
                    if let Some(Mark::VLine { label: l, .. }) = marks.get_mut(i) {
                        l.push_str(&format!(" | {label}"));
                    }
                    marks.push(Mark::VLine { x: z, label: String::new(), color: Some(c) });
                }
                _ => {
                    last = Some((marks.len(), z));
                    marks.push(Mark::VLine { x: z, label, color: Some(c) });
                }
            }
        }
        marks
    }

    /// The rotor drawn in its axial plane: shaft sections, every disc, damper journal (radius, land length) and
    /// bearings, radial position against axial position in mm, each station labelled with its node.
    pub fn geometry_chart(&self, title: impl Into<String>) -> Chart {
        let mm = 1e3;
        let r_disc = self.discs.iter().map(|d| 0.5 * d.outer_diameter_m).fold(0.0, f64::max);
        let r_max = r_disc.max(self.damper_radius_m) * mm;
        let mut c = Chart::new(title, "axial position z [mm]", "radial position [mm]")
            .x_range(-0.02 * self.shaft_length_m * mm, 1.02 * self.shaft_length_m * mm)
            .y_range(-1.45 * r_max, 1.45 * r_max)
            .legend(Legend::Right);
        // one invisible-width series per kind for the legend (the drawing itself is marks)
        let z_mid = 0.5 * self.shaft_length_m * mm;
        for (label, color) in [
            ("bearing (k, c)", BEARING_COLOR),
            ("disc", DISC_COLOR),
            ("MRSFD journal (R, L)", DAMPER_COLOR),
            ("shaft", 7),
        ] {
            c.push(Series::points(label, vec![z_mid], vec![f64::NAN]).with_color(color));
        }
        for &(z0, z1, d) in &self.sections {
            let r = 0.5 * d * mm;
            c.marks.push(Mark::Rect {
                x0: z0 * mm,
                y0: -r,
                x1: z1 * mm,
                y1: r,
                color: None,
                grey: Some(150),
                filled: true,
            });
        }
        for (i, d) in self.discs.iter().enumerate() {
            let zd = self.z_mm(d.node);
            let (rd, td) = (0.5 * d.outer_diameter_m * mm, 0.5 * d.thickness_m * mm);
            c.marks.push(Mark::Rect {
                x0: zd - td,
                y0: -rd,
                x1: zd + td,
                y1: rd,
                color: Some(DISC_COLOR),
                grey: None,
                filled: true,
            });
            c.marks.push(Mark::Text {
                x: zd,
                y: rd,
                text: format!("{}, node {} ({:.2} kg)", self.disc_label(i), d.node, d.mass_kg),
                offset_px: (-60, -22),
                dot: false,
                color: Some(DISC_COLOR),
            });
        }
        let zs = self.z_mm(self.damper_node);
        let (rs, ls) = (self.damper_radius_m * mm, 0.5 * self.damper_length_m * mm);
        c.marks.push(Mark::Rect {
            x0: zs - ls,
            y0: -rs,
            x1: zs + ls,
            y1: rs,
            color: Some(DAMPER_COLOR),
            grey: None,
            filled: false,
        });
        c.marks.push(Mark::Text {
            x: zs,
            y: -rs,
            text: format!("MRSFD, node {} (c = {:.0} um)", self.damper_node, self.damper_clearance_m * 1e6),
            offset_px: (-190, 6),
            dot: false,
            color: Some(DAMPER_COLOR),
        });
        for (i, b) in self.bearings.iter().enumerate() {
            let n = b.node;
            let zb = self.z_mm(n);
            let rb = 0.5 * self.shaft_diameter_at_m(zb / mm) * mm;
            let (w, h) = (0.012 * self.shaft_length_m * mm, 0.25 * r_max);
            c.marks.push(Mark::Rect {
                x0: zb - w,
                y0: -rb - h,
                x1: zb + w,
                y1: -rb,
                color: Some(BEARING_COLOR),
                grey: None,
                filled: true,
            });
            c.marks.push(Mark::Rect {
                x0: zb - w,
                y0: rb,
                x1: zb + w,
                y1: rb + h,
                color: Some(BEARING_COLOR),
                grey: None,
                filled: true,
            });
            c.marks.push(Mark::Text {
                x: zb,
                y: -rb - h,
                text: format!("B{}, node {}", i + 1, n),
                offset_px: (-30, 6),
                dot: false,
                color: Some(BEARING_COLOR),
            });
        }
        c
    }

    /// `(quantity, value)` rows describing the rotor, for reports.
    pub fn data_rows(&self) -> Vec<(String, String)> {
        let sections: Vec<String> = self
            .sections
            .iter()
            .map(|s| format!("{:.1}-{:.1} mm: {:.1} mm", s.0 * 1e3, s.1 * 1e3, s.2 * 1e3))
            .collect();
        let mut rows = vec![
            ("shaft length".into(), format!("{:.1} mm, {} nodes", self.shaft_length_m * 1e3, self.node_z_m.len())),
            ("shaft sections (z range: diameter)".into(), sections.join("; ")),
            ("rotor mass (shaft + discs)".into(), format!("{:.3} kg", self.rotor_mass_kg)),
        ];
        for (i, d) in self.discs.iter().enumerate() {
            rows.push((
                self.disc_label(i),
                format!(
                    "node {} (z = {:.1} mm), OD {:.1} mm, thickness {:.1} mm, {:.3} kg",
                    d.node,
                    self.z_mm(d.node),
                    d.outer_diameter_m * 1e3,
                    d.thickness_m * 1e3,
                    d.mass_kg
                ),
            ));
        }
        for (i, b) in self.bearings.iter().enumerate() {
            rows.push((
                format!("bearing B{}", i + 1),
                format!(
                    "node {} (z = {:.1} mm), kx / ky {:.3e} / {:.3e} N/m, cx / cy {:.0} / {:.0} N s/m",
                    b.node,
                    self.z_mm(b.node),
                    b.kx_n_m,
                    b.ky_n_m,
                    b.cx_ns_m,
                    b.cy_ns_m
                ),
            ));
        }
        rows.extend([
            (
                "MRSFD".into(),
                format!(
                    "node {} (z = {:.1} mm), R {:.1} mm, L {:.1} mm, c {:.0} um, mu_f {:.3} Pa s",
                    self.damper_node,
                    self.z_mm(self.damper_node),
                    self.damper_radius_m * 1e3,
                    self.damper_length_m * 1e3,
                    self.damper_clearance_m * 1e6,
                    self.damper_mu_f_pa_s
                ),
            ),
            (
                "unbalance".into(),
                format!(
                    "node {}, {:.3e} kg m ({:.1} g mm)",
                    self.unbalance_node,
                    self.unbalance_kg_m,
                    self.unbalance_kg_m * 1e6
                ),
            ),
            ("operating speed".into(), format!("{:.0} rpm", self.operating_rpm)),
        ]);
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_layout_has_the_rig_stations_and_sections() {
        let spec = RotorSpec::default();
        let l = RotorLayout::of(&spec);
        assert_eq!(l.node_z_m.len(), spec.n_nodes());
        // the five sections of the built-in shaft, covering it end to end
        assert_eq!(l.sections.len(), spec.shaft.segments.len());
        assert!(l.sections[0].0.abs() < 1e-12 && (l.sections.last().unwrap().1 - spec.shaft.length_m).abs() < 1e-9);
        let dn = spec.first_disc().unwrap().node;
        assert!((l.z_mm(dn) - 1e3 * (dn - 1) as f64 * spec.element_length_m()).abs() < 1e-9);
        let st = l.stations();
        assert_eq!(st.len(), spec.bearings.nodes().len() + spec.all_discs().len() + 1);
        // one line per station; the damper (node 40) and the disc (node 48) 78 mm apart have their own labels, at
        // node 44 (39 mm) they share one
        let labels = |l: &RotorLayout| -> Vec<String> {
            let marks = l.station_marks();
            assert_eq!(marks.len(), l.stations().len());
            marks
                .iter()
                .filter_map(|m| if let Mark::VLine { label, .. } = m { Some(label.clone()) } else { None })
                .collect()
        };
        assert_eq!(labels(&l), ["B1", "MRSFD", "disc", "B2"]);
        let mut near = spec.clone();
        near.disc.as_mut().unwrap().node = 44;
        assert_eq!(labels(&RotorLayout::of(&near)), ["B1", "MRSFD | disc", "", "B2"]);
        let chart = l.geometry_chart("rotor");
        // shaft sections + disc + damper + 2 rects per bearing, and a text per station
        let rects = chart.marks.iter().filter(|m| matches!(m, Mark::Rect { .. })).count();
        assert_eq!(rects, l.sections.len() + l.discs.len() + 1 + 2 * l.bearings.len());
        let p = std::env::temp_dir().join(format!("rotor-geometry-{}.png", std::process::id()));
        plots::line_chart(&p, &chart.size(1100, 420)).unwrap();
    }
}
