//! `curator inspect`: what curator reads from files, one report per file, as text or JSON lines.

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_ingest::InspectReport;

use crate::output::exit_for;

/// Replaces each folder by the files under it, in name order.
pub fn expand_folders(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for path in paths {
        if !path.is_dir() {
            files.push(path.clone());
            continue;
        }
        let mut stack = vec![path.clone()];
        let mut found = Vec::new();
        while let Some(folder) = stack.pop() {
            match std::fs::read_dir(&folder) {
                Ok(entries) => {
                    for entry in entries.flatten() {
                        let entry_path = entry.path();
                        if entry.file_type().is_ok_and(|t| t.is_dir()) {
                            stack.push(entry_path);
                        } else {
                            found.push(entry_path);
                        }
                    }
                }
                // Reported as an unreadable file by inspect itself.
                Err(_) => found.push(folder),
            }
        }
        found.sort();
        files.extend(found);
    }
    files
}

pub fn inspect(
    files: &[PathBuf],
    json: bool,
    options: curator_ingest::InspectOptions,
    jobs: usize,
) -> Result<ExitCode> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let mut failed = false;
    let mut write_error = None;
    curator_ingest::inspect_files(files, jobs, options, |report| {
        if write_error.is_some() {
            return;
        }
        failed |= report.metadata.error.is_some();
        let written = if json {
            serde_json::to_writer(&mut out, &report)
                .map_err(io::Error::from)
                .and_then(|()| out.write_all(b"\n"))
        } else {
            write_inspect_text(&mut out, &report)
        };
        if let Err(error) = written {
            write_error = Some(error);
        }
    });
    if let Some(error) = write_error {
        // A closed pipe (`curator inspect … | head`) is the reader's choice, not a failure.
        if error.kind() != io::ErrorKind::BrokenPipe {
            return Err(error).context("writing the report");
        }
        return Ok(ExitCode::SUCCESS);
    }
    match out.flush() {
        Err(error) if error.kind() != io::ErrorKind::BrokenPipe => {
            return Err(error).context("writing the report");
        }
        _ => {}
    }
    Ok(exit_for(!failed))
}

fn write_inspect_text(out: &mut impl Write, report: &InspectReport) -> io::Result<()> {
    let m = &report.metadata;
    let text = |v: &Option<String>| v.clone().unwrap_or_else(|| "-".into());
    writeln!(out, "{}", report.path.display())?;
    if let Some(error) = &m.error {
        writeln!(out, "  error:        {error}")?;
    }
    writeln!(
        out,
        "  sha256:       {}",
        report.sha256.map_or_else(|| "-".into(), |s| s.to_hex())
    )?;
    writeln!(
        out,
        "  bytes:        {}",
        report.bytes.map_or_else(|| "-".into(), |b| b.to_string())
    )?;
    writeln!(out, "  type:         {}", text(&m.media_type))?;
    if let (Some(w), Some(h)) = (m.width, m.height) {
        writeln!(out, "  size:         {w}×{h}")?;
    }
    if let Some(o) = m.orientation {
        writeln!(out, "  orientation:  {o}")?;
    }
    if m.camera_make.is_some() || m.camera_model.is_some() {
        writeln!(
            out,
            "  camera:       {} / {}",
            text(&m.camera_make),
            text(&m.camera_model)
        )?;
    }
    if let Some(at) = &m.captured_at {
        let offset = m.captured_at_offset.as_deref().unwrap_or("");
        let utc = m
            .captured_at_utc
            .as_ref()
            .map(|u| format!(" ({u})"))
            .unwrap_or_default();
        writeln!(out, "  captured:     {at}{offset}{utc}")?;
    }
    if let (Some(lat), Some(lon)) = (m.gps_latitude, m.gps_longitude) {
        let alt = m
            .gps_altitude_m
            .map(|a| format!(", {a:.1} m"))
            .unwrap_or_default();
        writeln!(out, "  gps:          {lat:.6}, {lon:.6}{alt}")?;
    }
    if let Some(video) = &report.video {
        writeln!(
            out,
            "  video:        {} frames over {:.3} s ({}, timescale {}){}",
            video.frame_count,
            video.duration_s,
            video.codec.as_deref().unwrap_or("?"),
            video.timescale,
            video
                .rotation_deg
                .filter(|r| *r != 0)
                .map(|r| format!(", rotated {r}°"))
                .unwrap_or_default()
        )?;
        if let Some(created) = &video.creation_time {
            writeln!(out, "  created:      {created} (container creation_time)")?;
        }
        if let Some(frames) = &video.frames_pts_s {
            for (index, pts) in frames.iter().enumerate() {
                writeln!(out, "  frame {index:>6}: {pts:.6} s")?;
            }
        }
    }
    for warning in &m.warnings {
        writeln!(out, "  warning:      {warning}")?;
    }
    Ok(())
}
