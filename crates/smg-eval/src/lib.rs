//! The paper's evaluation on the project's own held-out data:
//! * [`metrics`] and [`frechet`]: the metric definitions;
//! * [`classifier`], [`classifier_file`], [`train_classifier`]: the skill classifier behind FID and skill accuracy;
//! * [`mm`]: the motion-matching baseline;
//! * [`runner`] and [`evaluate`]: replaying held-out controls through a method and scoring it;
//! * [`interval`]: how far a score on a few clips can be trusted (a bootstrap over clips);
//! * [`session`]: the page's kind of session (the standing start, a timed script, tens of seconds).

pub mod classifier;
pub mod classifier_file;
pub mod evaluate;
pub mod frechet;
pub mod interval;
pub mod metrics;
pub mod mm;
pub mod runner;
pub mod session;
pub mod train_classifier;
