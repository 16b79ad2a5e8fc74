//! The image tests of a rendered frame: a sample whose image shows no body, or whose tau is
//! outside the split's filter, is redrawn from its stream and rendered again.

use std::time::Instant;

use pdhuman_render::RenderedImages;

use crate::labels;
use crate::sample::Rejection;

use super::GenerateError;
use super::draw::{Pending, redraw};
use super::pipeline::SplitRun;
use super::timing::Stage;

/// A sample that passed every test, with its images (`None` in records-only mode).
pub(super) struct Accepted<'a> {
    pub pending: Pending<'a>,
    pub images: Option<RenderedImages>,
    pub distortion: Vec<f32>,
    pub tau: Option<f64>,
    pub bbox: [f64; 4],
}

impl<'a> Accepted<'a> {
    /// A records-only sample: nothing is rendered, so its box is the projected vertices'.
    pub(super) fn without_images(pending: Pending<'a>) -> Self {
        let bbox = pending.draw.figures.projected_bbox.unwrap_or([0.0; 4]);
        Accepted {
            pending,
            images: None,
            distortion: Vec::new(),
            tau: None,
            bbox,
        }
    }
}

/// What the image tests made of a frame.
pub(super) enum Verdict<'a> {
    // Both boxed: a few kilobytes each, of different sizes.
    Accepted(Box<Accepted<'a>>),
    /// Rejected, and already redrawn from its stream: to be rendered again.
    Redrawn(Box<Pending<'a>>),
}

/// The image tests of one rendered frame; a rejected sample is redrawn here.
pub(super) fn test_frame<'a>(
    run: &SplitRun,
    mut pending: Pending<'a>,
    images: RenderedImages,
) -> Result<Verdict<'a>, GenerateError> {
    let testing = Instant::now();
    let distortion = labels::distortion_image(&images.depth, pending.draw.t_z());
    let tau = f64::from(labels::tau(&distortion));
    let verdict = match labels::body_bbox(&images.depth, images.width) {
        None => Err(Rejection::EmptyImage),
        Some(_) if !(run.settings.tau_min..run.settings.tau_max).contains(&tau) => {
            Err(Rejection::Tau)
        }
        Some(bbox) => Ok(bbox),
    };
    run.clock.add(Stage::Labels, testing);
    Ok(match verdict {
        Ok(bbox) => Verdict::Accepted(Box::new(Accepted {
            pending,
            images: Some(images),
            distortion,
            tau: Some(tau),
            bbox,
        })),
        Err(reason) => {
            redraw(run, &mut pending, reason)?;
            Verdict::Redrawn(Box::new(pending))
        }
    })
}
