//! Where episodes lie in an input: between start and end markers on an event topic, between
//! silences of a topic longer than a gap, or one per input file.

use crate::input::Input;
use crate::spec::{BuildSpec, Episodes, Unterminated};
use crate::{Error, MarkerProblem};

/// One episode's window [start, end] in ns, with the marker's task text.
pub struct Window {
    pub start: i64,
    pub end: i64,
    pub task: String,
}

pub fn windows(
    spec: &BuildSpec,
    input: &Input,
    notes: &mut Vec<String>,
) -> Result<Vec<Window>, Error> {
    let src = input.source.display();
    match &spec.episodes {
        Episodes::Markers { topic, field, start, end, unterminated } => {
            let refuse = |problem| Error::Markers {
                input: input.source.clone(),
                topic: topic.clone(),
                problem,
            };
            let mut out = Vec::new();
            let mut open: Option<(i64, String)> = None;
            for (time, text) in input.strings(topic, field, &spec.clock)? {
                if let Some(rest) = text.strip_prefix(start.as_str()) {
                    if let Some((t0, _)) = &open {
                        return Err(refuse(MarkerProblem::StartInside { at: time, open: *t0 }));
                    }
                    open = Some((time, rest.trim().to_owned()));
                } else if text.starts_with(end.as_str()) {
                    let (t0, task) = open.take().ok_or_else(|| {
                        refuse(MarkerProblem::EndWithoutStart { at: time, text: text.clone() })
                    })?;
                    out.push(Window { start: t0, end: time, task });
                }
            }
            if let Some((t0, task)) = open {
                match unterminated {
                    Unterminated::Error => {
                        return Err(refuse(MarkerProblem::Unterminated { open: t0 }))
                    }
                    Unterminated::Drop => notes.push(format!(
                        "{src}: the episode started at {t0} ns has no end marker: dropped"
                    )),
                    Unterminated::End => {
                        let mut last = t0;
                        for f in &spec.observation {
                            last = last.max(
                                input.times(&f.topic, &spec.clock)?.last().copied().unwrap_or(t0),
                            );
                        }
                        notes.push(format!("{src}: the episode started at {t0} ns has no end marker: ended at the last sample ({last} ns)"));
                        out.push(Window { start: t0, end: last, task });
                    }
                }
            }
            Ok(out)
        }
        Episodes::Gap { topic, gap } => {
            let times = input.times(topic, &spec.clock)?;
            let gap_ns = (gap * 1e9) as i64;
            let mut out = Vec::new();
            let mut s = 0;
            for i in 1..=times.len() {
                if i == times.len() || times[i] - times[i - 1] > gap_ns {
                    out.push(Window { start: times[s], end: times[i - 1], task: String::new() });
                    s = i;
                }
            }
            Ok(out)
        }
        Episodes::File { topic } => {
            let times = input.times(topic, &spec.clock)?;
            Ok(times
                .first()
                .zip(times.last())
                .map(|(a, b)| vec![Window { start: *a, end: *b, task: String::new() }])
                .unwrap_or_default())
        }
    }
}
