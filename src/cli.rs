//! Command-line interface.

use anyhow::{bail, Context};
use clap::{Parser, Subcommand};
use facerig::{Expression, ExpressionSpec, FacePose};
use raster::{Frame, Shading};
use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;
use studio::cast;
use studio::{self, HeadMotion, Studio};

/// A frame size `WxH`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
}

impl FromStr for Resolution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("`{s}` is not WxH (e.g. 640x480)"))?;
        let w: usize = w
            .trim()
            .parse()
            .map_err(|_| format!("width `{w}` is not a number"))?;
        let h: usize = h
            .trim()
            .parse()
            .map_err(|_| format!("height `{h}` is not a number"))?;
        if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
            return Err(format!("{w}x{h} is outside 16..4096 on a side"));
        }
        Ok(Resolution {
            width: w,
            height: h,
        })
    }
}

#[derive(Parser)]
#[command(
    name = "facegreet",
    version,
    about = "Greeting movies of a talking 3D face, rendered on the CPU"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the available characters: id, name, triangle count.
    Characters,
    /// Render one expression to a PNG.
    Still {
        /// Character id (see `facegreet characters`).
        #[arg(long)]
        character: String,
        /// NAME[:INTENSITY]: neutral, happiness, sadness, surprise, fear, anger, disgust; 0..1.
        #[arg(long, default_value = "neutral")]
        expression: String,
        /// Picture size.
        #[arg(long, default_value = "640x480")]
        size: Resolution,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// A labelled contact sheet of neutral and the six expressions.
    Sheet {
        /// Character id.
        #[arg(long)]
        character: String,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Export the character as glTF 2.0 binary.
    Export {
        /// Character id.
        #[arg(long)]
        character: String,
        /// Output .glb.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the greeting site: catalogue, previews, share links, JSON API, render queue.
    Serve {
        /// Listen address (default 127.0.0.1:8080).
        #[arg(long)]
        addr: Option<std::net::SocketAddr>,
        /// Data directory (default ./data): database, media.
        #[arg(long)]
        data_dir: Option<PathBuf>,
        /// Config file (default ./facegreet.toml when present).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Check a running service (exit 0 when /healthz answers 200): the Docker health check.
    Health {
        /// Health URL (http only).
        #[arg(long, default_value = "http://127.0.0.1:8080/healthz")]
        url: String,
    },
    /// Speak a text with eSpeak NG and write a message (message.json + voice.wav) into DIR.
    Tts {
        /// Language: en, yue, cmn, es, fr, de, or any eSpeak NG voice name.
        #[arg(long)]
        lang: String,
        /// The text, as shown.
        #[arg(long)]
        text: String,
        /// What to say instead, if it differs (pinyin for cmn).
        #[arg(long)]
        speak: Option<String>,
        /// Message id.
        #[arg(long, default_value = "message")]
        id: String,
        /// Category slug.
        #[arg(long, default_value = "")]
        category: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a greeting movie: pc (MP4 640x480), mobile (MP4 320x240), gif, poster (PNG).
    Render {
        /// Character id.
        #[arg(long)]
        character: String,
        /// A message file (or its directory).
        #[arg(long, conflicts_with = "text")]
        message: Option<PathBuf>,
        /// Or a text to speak now (needs eSpeak NG).
        #[arg(long, requires = "lang")]
        text: Option<String>,
        /// Language of --text.
        #[arg(long)]
        lang: Option<String>,
        /// NAME[:INTENSITY] held over the greeting (replaces the message's expression track).
        #[arg(long)]
        expression: Option<String>,
        /// pc, mobile, gif or poster.
        #[arg(long, default_value = "pc")]
        format: movie::Format,
        /// Output file.
        #[arg(long)]
        out: PathBuf,
        /// Render threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Render a message end to end (tracks → frames → H.264 + AAC → MP4) and print one JSON
    /// line with wall time and per-stage times.
    Movie {
        /// Character id.
        #[arg(long, default_value = "ada")]
        character: String,
        /// Message directory.
        #[arg(long)]
        message: PathBuf,
        /// pc, mobile, gif or poster.
        #[arg(long, default_value = "pc")]
        format: movie::Format,
        /// Repetitions (the best is reported, and the median).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Render threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Render N frames of the head turning with expressions changing; prints one JSON line.
    Render {
        /// Character id.
        #[arg(long)]
        character: String,
        /// Frame size.
        #[arg(long, default_value = "640x480")]
        size: Resolution,
        /// Number of frames.
        #[arg(long, default_value_t = 100)]
        frames: usize,
        /// Render threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Samples per pixel (1 or 4).
        #[arg(long, default_value_t = 4)]
        samples: usize,
        /// `studio` (the product's lighting) or `lambert` (depth + Lambert + ambient).
        #[arg(long, default_value = "studio")]
        shading: String,
    },
}

/// Entry point: run, print errors plainly, exit non-zero on failure.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn parse_expression(s: &str) -> anyhow::Result<ExpressionSpec> {
    ExpressionSpec::from_str(s).map_err(|e| anyhow::anyhow!("{e}"))
}

fn run(cmd: Cmd) -> anyhow::Result<()> {
    match cmd {
        Cmd::Characters => {
            for (id, name) in cast::list() {
                match cast::load_mesh(&id) {
                    Ok((_, mesh, _)) => println!("{id}\t{name}\t{}", mesh.triangle_count()),
                    Err(e) => println!("{id}\t{name}\tunavailable: {e:#}"),
                }
            }
            Ok(())
        }
        Cmd::Still {
            character,
            expression,
            size,
            out,
        } => {
            let spec = parse_expression(&expression)?;
            let head = cast::load(&character)?;
            let mut st = Studio::new(&head, size.width, size.height, 4, studio::default_threads())?;
            let frame = st.still(&studio::expression_pose(spec), HeadMotion::default())?;
            studio::png_io::write(&frame, &out)?;
            println!(
                "wrote {} ({}x{}, {} {:.2})",
                out.display(),
                size.width,
                size.height,
                spec.expression,
                spec.intensity
            );
            Ok(())
        }
        Cmd::Sheet { character, out } => {
            let head = cast::load(&character)?;
            let sheet = studio::contact_sheet(&head, 320, 300)?;
            studio::png_io::write(&sheet, &out)?;
            println!("wrote {} ({}x{})", out.display(), sheet.width, sheet.height);
            Ok(())
        }
        Cmd::Export { character, out } => {
            let (name, mesh, _) = cast::load_mesh(&character)?;
            let bytes = studio::gltf_io::export_glb(&mesh, &name);
            studio::atomic::write(&out, &bytes).context("writing the GLB")?;
            println!(
                "wrote {} ({} triangles, {} bytes)",
                out.display(),
                mesh.triangle_count(),
                bytes.len()
            );
            Ok(())
        }
        Cmd::Serve {
            addr,
            data_dir,
            config,
        } => {
            tracing_subscriber::fmt()
                .with_env_filter(
                    tracing_subscriber::EnvFilter::try_from_default_env()
                        .unwrap_or_else(|_| "info,sqlx=warn,tower_http=warn".into()),
                )
                .init();
            let env = |k: &str| std::env::var(k).ok();
            let cfg = crate::config::Config::load(config.as_deref(), &env, addr, data_dir)?;
            let rt = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            rt.block_on(crate::serve::run(cfg))
        }
        Cmd::Health { url } => health(&url),
        Cmd::Tts {
            lang,
            text,
            speak,
            id,
            category,
            out,
        } => {
            let m = studio::greeting::tts(&text, speak.as_deref(), &lang, &id, &category, &out)?;
            println!(
                "wrote {} ({:.2} s, {} phonemes)",
                out.join("message.json").display(),
                m.duration,
                m.phonemes.as_ref().map_or(0, |p| p.phonemes.len())
            );
            Ok(())
        }
        Cmd::Render {
            character,
            message,
            text,
            lang,
            expression,
            format,
            out,
            threads,
        } => render_cmd(
            &character,
            message.as_deref(),
            text.as_deref().zip(lang.as_deref()),
            expression.as_deref(),
            format,
            &out,
            threads.unwrap_or_else(studio::default_threads),
        ),
        Cmd::Bench {
            what:
                BenchCmd::Movie {
                    character,
                    message,
                    format,
                    runs,
                    threads,
                },
        } => {
            use studio::greeting;
            let msg = greeting::load_message(&message)?;
            let head = cast::load(&character)?;
            let t = std::time::Instant::now();
            // Part of loading a character: its level of detail for this picture size.
            head.lod_for(format.profile().height);
            let setup = t.elapsed().as_secs_f64();
            let dir = std::env::temp_dir().join(format!("facegreet-bench-{}", std::process::id()));
            std::fs::create_dir_all(&dir)?;
            let out = dir.join(format!("bench.{}", format.extension()));
            let threads = threads.unwrap_or_else(studio::default_threads);
            let mut reps = Vec::new();
            for _ in 0..runs.max(1) {
                reps.push(greeting::render(
                    &head,
                    &msg,
                    None,
                    format,
                    &out,
                    threads,
                    &|_, _| true,
                )?);
            }
            let _ = std::fs::remove_dir_all(&dir);
            reps.sort_by_key(|r| r.wall);
            let best = reps[0];
            let median = reps[reps.len() / 2];
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            println!(
                "{{\"format\":\"{format}\",\"character\":\"{character}\",\"seconds_of_video\":{:.3},\"frames\":{},\"bytes\":{},\"threads\":{threads},\"wall_s_best\":{:.4},\"wall_s_median\":{:.4},\"realtime_x\":{:.2},\"deform_ms\":{:.1},\"raster_ms\":{:.1},\"encode_ms\":{:.1},\"mux_ms\":{:.1},\"cpu_s_per_video_s\":{:.3},\"rig_setup_s\":{setup:.3}}}",
                best.duration,
                best.frames,
                best.bytes,
                best.wall.as_secs_f64(),
                median.wall.as_secs_f64(),
                best.duration / best.wall.as_secs_f64(),
                ms(best.deform),
                ms(best.raster),
                ms(best.encode),
                ms(best.mux),
                (best.deform + best.raster + best.encode + best.mux).as_secs_f64() / best.duration,
            );
            Ok(())
        }
        Cmd::Bench {
            what:
                BenchCmd::Render {
                    character,
                    size,
                    frames,
                    threads,
                    samples,
                    shading,
                },
        } => bench_render(&character, size, frames, threads, samples, &shading),
    }
}

fn health(url: &str) -> anyhow::Result<()> {
    use std::io::{Read, Write};
    let rest = url
        .strip_prefix("http://")
        .context("only http:// URLs are supported")?;
    let (host, path) = rest.split_once('/').unwrap_or((rest, ""));
    let mut s =
        std::net::TcpStream::connect(host).with_context(|| format!("connecting to {host}"))?;
    s.set_read_timeout(Some(std::time::Duration::from_secs(5)))?;
    write!(
        s,
        "GET /{path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )?;
    let mut resp = String::new();
    s.read_to_string(&mut resp)?;
    let status = resp.split_whitespace().nth(1).unwrap_or("");
    if status != "200" {
        bail!(
            "{url} answered {}",
            resp.lines().next().unwrap_or("nothing")
        );
    }
    println!("ok");
    Ok(())
}

fn render_cmd(
    character: &str,
    message: Option<&std::path::Path>,
    text: Option<(&str, &str)>,
    expression: Option<&str>,
    format: movie::Format,
    out: &std::path::Path,
    threads: usize,
) -> anyhow::Result<()> {
    use studio::greeting;
    let expression = match expression {
        Some(s) => {
            let spec = parse_expression(s)?;
            Some(tracks::ExpressionTrack::constant(
                spec.expression,
                spec.intensity,
            ))
        }
        None => None,
    };
    let tmpdir;
    let msg = match (message, text) {
        (Some(p), _) => greeting::load_message(p)?,
        (None, Some((t, l))) => {
            tmpdir = std::env::temp_dir().join(format!("facegreet-tts-{}", std::process::id()));
            greeting::tts(t, None, l, "cli", "", &tmpdir)?;
            let m = greeting::load_message(&tmpdir);
            let _ = std::fs::remove_dir_all(&tmpdir);
            m?
        }
        (None, None) => bail!("give --message FILE or --text T --lang L"),
    };
    let head = cast::load(character)?;
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(format!("{format}"));
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        true
    };
    let rep = greeting::render(&head, &msg, expression, format, out, threads, &progress)?;
    bar.finish_and_clear();
    let drawn = head.lod_for(format.profile().height).indices.len() / 3;
    println!(
        "wrote {} ({} bytes, {:.2} s, {} frames of {} triangles, {:.2} s wall: deform {:.0} ms, raster {:.0} ms, encode {:.0} ms, mux {:.0} ms)",
        out.display(),
        rep.bytes,
        rep.duration,
        rep.frames,
        drawn,
        rep.wall.as_secs_f64(),
        rep.deform.as_secs_f64() * 1e3,
        rep.raster.as_secs_f64() * 1e3,
        rep.encode.as_secs_f64() * 1e3,
        rep.mux.as_secs_f64() * 1e3,
    );
    Ok(())
}

fn bench_render(
    id: &str,
    size: Resolution,
    frames: usize,
    threads: usize,
    samples: usize,
    shading: &str,
) -> anyhow::Result<()> {
    if frames == 0 {
        bail!("--frames must be at least 1");
    }
    let head = cast::load(id)?;
    let mut st = Studio::new(&head, size.width, size.height, samples, threads)?;
    match shading {
        "studio" => {}
        "lambert" => st.set_shading(Shading::Lambert {
            dir: glam::Vec3::new(-0.4, 0.5, 0.77).normalize(),
            ambient: 0.2,
        }),
        other => bail!("unknown shading `{other}` (studio or lambert)"),
    }
    let mut frame = Frame {
        width: 0,
        height: 0,
        rgba: Vec::new(),
    };
    let (mut deform, mut raster) = (0.0, 0.0);
    let start = std::time::Instant::now();
    for i in 0..frames {
        let t = i as f32 / frames.max(2) as f32;
        // Cycle through the expressions, blending between neighbours.
        let k = t * 6.0;
        let (a, b) = (
            Expression::ALL[1 + (k as usize % 6)],
            Expression::ALL[1 + ((k as usize + 1) % 6)],
        );
        let f = (k.fract()) as f64;
        let ta = a.table();
        let tb = b.table();
        let mut w = ta.weights.scaled(1.0 - f);
        w.add_scaled(&tb.weights, f);
        let pose = FacePose {
            muscles: w,
            jaw: ta.jaw * (1.0 - f) + tb.jaw * f,
            blink: 0.0,
            gaze: [0.0, 0.0],
        };
        deform += st.pose(&pose);
        let t0 = std::time::Instant::now();
        let motion = HeadMotion {
            yaw: 0.5 * (t * std::f32::consts::TAU).sin(),
            pitch: 0.05 * (t * 9.0).sin(),
            roll: 0.0,
        };
        st.draw(motion, &mut frame)?;
        raster += t0.elapsed().as_secs_f64();
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{{\"frames\":{frames},\"seconds\":{secs:.4},\"fps\":{:.2},\"deform_ms\":{:.4},\"raster_ms\":{:.4}}}",
        frames as f64 / secs,
        deform * 1000.0 / frames as f64,
        raster * 1000.0 / frames as f64
    );
    Ok(())
}
