//! The paper's Figs. 2A, 2B, 2C and 3 as SVG pictures, from our solver on
//! the problems of docs/models.md:
//!
//! - `fig2a_torque_arm.svg`: joint angles of the torque-controlled arm's
//!   optimal reach;
//! - `fig2b_muscle_arm.svg`: the same for the muscle-controlled arm;
//! - `fig2c_pendulum.svg`: optimal pendulum trajectories in the phase plane
//!   from a grid of starts;
//! - `fig3_muscle_iterations.svg`: the muscle arm's joint angles after
//!   iterations 0, 1, 2, 4, 8 and at convergence, from the poor initial
//!   control u = 0.1.
//!
//! `cargo run --release --example figures [-- OUTPUT_DIR]` (default `figures/`)

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{solve, Options, Solution};
use std::fmt::Write as _;
use std::path::Path;

/// A minimal line plot: curves of (x, y) points with labels.
struct Plot {
    title: String,
    xlabel: String,
    ylabel: String,
    curves: Vec<(String, Vec<(f64, f64)>)>,
}

const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#7f7f7f",
];

impl Plot {
    fn svg(&self) -> String {
        let (w, h, left, right, top, bottom) = (640.0, 420.0, 70.0, 170.0, 40.0, 50.0);
        let pts = self.curves.iter().flat_map(|(_, c)| c.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let sx = |x: f64| left + (x - x0) / (x1 - x0) * (w - left - right);
        let sy = |y: f64| h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
            (left + w - right) / 2.0,
            self.title
        );
        // axes and ticks
        let _ = writeln!(
            s,
            r#"<rect x="{left}" y="{top}" width="{}" height="{}" fill="none" stroke="black"/>"#,
            w - left - right,
            h - top - bottom
        );
        // (no "-0.00" tick labels)
        let tidy = |v: f64| {
            if v.abs() < 1e-9 * (x1 - x0 + y1 - y0) {
                0.0
            } else {
                v
            }
        };
        for i in 0..=4 {
            let fx = tidy(x0 + (x1 - x0) * i as f64 / 4.0);
            let fy = tidy(y0 + (y1 - y0) * i as f64 / 4.0);
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{}" text-anchor="middle">{:.2}</text>"#,
                sx(fx),
                h - bottom + 16.0,
                fx
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{:.1}" text-anchor="end">{:.2}</text>"#,
                left - 6.0,
                sy(fy) + 4.0,
                fy
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            (left + w - right) / 2.0,
            h - 12.0,
            self.xlabel
        );
        let _ = writeln!(
            s,
            r#"<text x="16" y="{}" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>"#,
            (top + h - bottom) / 2.0,
            (top + h - bottom) / 2.0,
            self.ylabel
        );
        for (i, (label, c)) in self.curves.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let path: Vec<String> = c
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{color}" stroke-width="1.6" points="{}"/>"#,
                path.join(" ")
            );
            if !label.is_empty() {
                let ly = top + 14.0 + 16.0 * i as f64;
                let _ = writeln!(
                    s,
                    r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{color}" stroke-width="2"/><text x="{}" y="{}">{label}</text>"#,
                    w - right + 10.0,
                    w - right + 30.0,
                    w - right + 36.0,
                    ly + 4.0
                );
            }
        }
        s.push_str("</svg>\n");
        s
    }
}

/// θ1(t) and θ2(t) of a solution, with a label suffix.
fn angles(sol: &Solution, dt: f64, suffix: &str) -> Vec<(String, Vec<(f64, f64)>)> {
    (0..2)
        .map(|j| {
            let pts = (0..=sol.horizon)
                .map(|k| (k as f64 * dt, sol.x(k)[j]))
                .collect();
            (format!("θ{}{suffix}", j + 1), pts)
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "figures".into());
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir)?;
    let opts = Options::default();

    // Fig. 2A: torque arm
    let s = TorqueArmReach::default();
    let sol = solve(&s.problem()?, Some(&s.initial_controls()), &opts)?;
    let plot = Plot {
        title: "Fig. 2A: torque-controlled arm, optimal reach".into(),
        xlabel: "time (s)".into(),
        ylabel: "joint angle (rad)".into(),
        curves: angles(&sol, s.dt, ""),
    };
    std::fs::write(dir.join("fig2a_torque_arm.svg"), plot.svg())?;

    // Fig. 2B: muscle arm
    let s = MuscleArmReach::default();
    let problem = s.problem()?;
    let sol = solve(&problem, Some(&s.initial_controls()), &opts)?;
    let plot = Plot {
        title: "Fig. 2B: muscle-controlled arm, optimal reach".into(),
        xlabel: "time (s)".into(),
        ylabel: "joint angle (rad)".into(),
        curves: angles(&sol, s.dt, ""),
    };
    std::fs::write(dir.join("fig2b_muscle_arm.svg"), plot.svg())?;

    // Fig. 3: muscle arm, trajectory after k iterations (k = 0: the initial
    // controls); each is a deterministic solve stopped at max_iter = k
    let mut curves = Vec::new();
    for k in [0, 1, 2, 4, 8, 200] {
        let it = solve(
            &problem,
            Some(&s.initial_controls()),
            &Options {
                max_iter: k,
                ..opts.clone()
            },
        )?;
        let label = if k == 200 {
            format!("it {} (converged)", it.iterations)
        } else {
            format!("it {k}")
        };
        let pts = (0..=it.horizon).map(|j| (it.x(j)[0], it.x(j)[1])).collect();
        curves.push((label, pts));
    }
    let plot = Plot {
        title: "Fig. 3: muscle arm, trajectories by iteration".into(),
        xlabel: "shoulder angle θ1 (rad)".into(),
        ylabel: "elbow angle θ2 (rad)".into(),
        curves,
    };
    std::fs::write(dir.join("fig3_muscle_iterations.svg"), plot.svg())?;

    // Fig. 2C: pendulum phase plane from a grid of starts
    let mut curves = Vec::new();
    for start in PendulumSwingUp::start_grid(3, 4) {
        let p = PendulumSwingUp {
            x0: start,
            ..PendulumSwingUp::default()
        };
        let sol = solve(&p.problem()?, Some(&p.initial_controls()), &opts)?;
        let pts = (0..=sol.horizon)
            .map(|k| (sol.x(k)[0], sol.x(k)[1]))
            .collect();
        curves.push((String::new(), pts));
    }
    let plot = Plot {
        title: "Fig. 2C: inverted pendulum, optimal trajectories".into(),
        xlabel: "θ (rad, 0 = upright)".into(),
        ylabel: "θ̇ (rad/s)".into(),
        curves,
    };
    std::fs::write(dir.join("fig2c_pendulum.svg"), plot.svg())?;
    println!("wrote 4 figures to {}", dir.display());
    Ok(())
}
