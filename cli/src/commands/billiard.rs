//! `turboray billiard`: play on a billiard table in the terminal and render moments of the
//! game; with `--trajectory` or `--export`, simulate a shot file without a terminal.

use crate::game::shot_file::{self, ShotSpec};
use crate::Failure;
use std::path::{Path, PathBuf};
use turboray::billiard::export::{self, Moment, Preset};
use turboray::billiard::simulate;

#[derive(clap::Args)]
pub struct BilliardArgs {
    /// The room to render moments in (a RAY file; its <Render> is replaced and the balls
    /// added). Default: a room generated for the table.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// A shot file (JSON: table, params, balls, strike, sample_times).
    #[arg(long)]
    pub shot: Option<PathBuf>,
    /// Simulate the shot and write its events, states and samples here (JSON), without a
    /// terminal.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Write the RAY scene of one moment of the shot here, without a terminal.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// The moment to export: the time the shutter closes (s).
    #[arg(long, default_value_t = 0.0)]
    pub moment: f64,
    /// How long the shutter is open before the moment (s); 0 gives a still.
    #[arg(long, default_value_t = 0.0)]
    pub shutter: f64,
    /// Camera preset: end, corner, side or top.
    #[arg(long, default_value = "end")]
    pub camera: String,
    /// Camera position instead of a preset: X,Y,Z in the table's frame (metres, z up).
    #[arg(long, requires = "target")]
    pub eye: Option<String>,
    /// The point the camera looks at, X,Y,Z (metres, z up).
    #[arg(long, requires = "eye")]
    pub target: Option<String>,
    /// Horizontal field of view in degrees (default: the preset's).
    #[arg(long)]
    pub fov: Option<f64>,
    /// Shadow rays per light of the generated room.
    #[arg(long, default_value_t = 16)]
    pub light_samples: u32,
    /// Fraction of the shutter spent opening and again closing, 0 to 0.5.
    #[arg(long, default_value_t = 0.0)]
    pub ramp: f64,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x400")]
    pub size: String,
    /// 4×4 antialiasing.
    #[arg(long)]
    pub aa: bool,
    /// Time rays per pixel sample (nested motion blur).
    #[arg(long, default_value_t = 16)]
    pub motion_samples: u32,
    /// The motion mask (rays over the shutter only where something moves).
    #[arg(long)]
    pub mask: bool,
    /// 5D ray tracing with this many rays per pixel (0: nested).
    #[arg(long, default_value_t = 0)]
    pub five_d: u32,
    /// Where the game writes renders, scenes and shot files (default: the current directory).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// How the render dialog's preview is drawn: auto (ask the terminal), kitty, sixel,
    /// iterm2 or halfblocks, as in the studio.
    #[arg(long, default_value = "auto")]
    pub graphics: String,
}

fn read(path: &Path) -> Result<String, Failure> {
    std::fs::read_to_string(path)
        .map_err(|e| Failure::bad_input(format!("{}: cannot read: {e}", path.display())))
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    turboray::film::output::write_atomic(path, text.as_bytes())
        .map_err(|e| Failure::failed(format!("cannot write {}: {e}", path.display())))
}

/// WIDTHxHEIGHT.
pub fn parse_size(s: &str) -> Option<(u32, u32)> {
    let (w, h) = s.split_once('x')?;
    let (w, h) = (w.parse().ok()?, h.parse().ok()?);
    ((1..=16384).contains(&w) && (1..=16384).contains(&h)).then_some((w, h))
}

pub fn run(a: BilliardArgs) -> Result<(), Failure> {
    let spec = match &a.shot {
        Some(p) => Some(shot_file::parse(p, &read(p)?).map_err(Failure::bad_input)?),
        None => None,
    };
    let room = match &a.scene {
        Some(p) => {
            let text = read(p)?;
            // The room must be a valid scene on its own.
            turboray::format::parse_str(p, &text)?;
            Some((text, p.clone()))
        }
        None => None,
    };
    let size = parse_size(&a.size).ok_or_else(|| {
        Failure::bad_input(format!("--size {}: use WIDTHxHEIGHT, e.g. 640x400", a.size))
    })?;
    if a.trajectory.is_none() && a.export.is_none() {
        // Moments of a user's room are written beside it, so its relative files resolve.
        let beside_room = room
            .as_ref()
            .and_then(|(_, p)| p.parent().map(PathBuf::from))
            .filter(|p| !p.as_os_str().is_empty());
        let out_dir = a
            .out_dir
            .or(beside_room)
            .unwrap_or_else(|| PathBuf::from("."));
        let graphics = a
            .graphics
            .parse()
            .map_err(|e| Failure::bad_input(format!("--graphics {e}")))?;
        return crate::game::run(crate::game::GameOptions {
            shot: spec,
            room,
            out_dir,
            render_size: size,
            color: None,
            graphics,
        })
        .map_err(Failure::failed);
    }
    let Some(spec) = spec else {
        return Err(Failure::bad_input(
            "--trajectory and --export need a --shot file",
        ));
    };
    let tr = simulate(&spec.shot).map_err(|e| Failure::bad_input(e.to_string()))?;
    if let Some(out) = &a.trajectory {
        write(out, &shot_file::trajectory_json(&spec, &tr))?;
    }
    if let Some(out) = &a.export {
        let moment = moment_of(&a, &spec)?;
        if !(1..=65536).contains(&a.light_samples) {
            return Err(Failure::bad_input("--light-samples must be in 1..65536"));
        }
        let room = room.map(|(text, _)| text).unwrap_or_else(|| {
            export::room_ray_with(&spec.shot.table, &spec.shot.params, a.light_samples)
        });
        let text = export::moment_ray(&room, &tr, &spec.shot.balls, &moment)
            .map_err(|e| Failure::bad_input(format!("room: {e}")))?;
        // What is written must read back.
        turboray::format::parse_str(out, &text)
            .map_err(|e| Failure::failed(format!("the exported scene does not parse: {e}")))?;
        // The marked balls' textures go beside the scene, which names them relatively.
        let dir = out.parent().unwrap_or(std::path::Path::new(""));
        turboray::billiard::markings::BallTextures::default()
            .write(dir, &spec.shot.balls)
            .map_err(|e| Failure::failed(format!("cannot write {e}")))?;
        write(out, &text)?;
    }
    Ok(())
}

fn moment_of(a: &BilliardArgs, spec: &ShotSpec) -> Result<Moment, Failure> {
    let preset = Preset::from_name(&a.camera).ok_or_else(|| {
        Failure::bad_input(format!(
            "--camera {}: use end, corner, side or top",
            a.camera
        ))
    })?;
    let (width, height) = parse_size(&a.size).unwrap_or((640, 400));
    if !(a.moment.is_finite() && a.moment >= 0.0) {
        return Err(Failure::bad_input("--moment must be a time >= 0"));
    }
    if !(a.shutter.is_finite() && a.shutter >= 0.0 && a.shutter <= a.moment) {
        return Err(Failure::bad_input(
            "--shutter must be >= 0 and at most --moment (the shutter opens at moment - shutter)",
        ));
    }
    if !(0.0..=0.5).contains(&a.ramp) {
        return Err(Failure::bad_input("--ramp must be in [0, 0.5]"));
    }
    let mut camera = preset.camera(&spec.shot.table);
    if let (Some(eye), Some(target)) = (&a.eye, &a.target) {
        camera.eye = parse_point(eye, "--eye")?;
        camera.target = parse_point(target, "--target")?;
    }
    if let Some(fov) = a.fov {
        if !(fov > 0.0 && fov < 180.0) {
            return Err(Failure::bad_input(
                "--fov must be between 0 and 180 degrees",
            ));
        }
        camera.fov = fov;
    }
    if !(1..=65536).contains(&a.motion_samples) || a.five_d > 65536 {
        return Err(Failure::bad_input(
            "--motion-samples and --five-d must be in 1..65536",
        ));
    }
    Ok(Moment {
        time: a.moment,
        shutter: a.shutter,
        camera,
        width,
        height,
        aa: a.aa,
        motion_samples: a.motion_samples,
        mask: a.mask,
        five_d: a.five_d,
        ramp: a.ramp,
    })
}

/// X,Y,Z.
fn parse_point(s: &str, flag: &str) -> Result<glam::DVec3, Failure> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| Failure::bad_input(format!("{flag} {s}: use X,Y,Z in metres")))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::DVec3::new(x, y, z)),
        _ => Err(Failure::bad_input(format!(
            "{flag} {s}: use X,Y,Z in metres"
        ))),
    }
}
