//! A reader for CommonRoad scenario files (2018b and 2020a; `.xml` or `.xml.gz`): the lanelet
//! network, the dynamic obstacles with their recorded trajectories, and the planning
//! problem's initial state where present.
//!
//! Only what the traffic benchmark needs is read: lanelet bounds and their successor and
//! same-direction adjacency, rectangular obstacle shapes, and per-step position, orientation
//! and speed. Every error names the file and the element; nothing here panics on bad input.

use flate2::read::GzDecoder;
use roxmltree::{Document, Node};
use std::io::Read;
use std::path::Path;

/// A point of the plane, m.
pub type Point = (f64, f64);

/// One lanelet: its two bounds (same number of points, in driving direction) and its links.
#[derive(Clone, Debug, PartialEq)]
pub struct Lanelet {
    /// Lanelet id.
    pub id: u64,
    /// Left bound, in driving direction.
    pub left: Vec<Point>,
    /// Right bound.
    pub right: Vec<Point>,
    /// Lanelets this one continues.
    pub predecessors: Vec<u64>,
    /// Lanelets continuing this one.
    pub successors: Vec<u64>,
    /// The lanelet to the left when it runs in the same direction.
    pub left_same: Option<u64>,
    /// The lanelet to the right when it runs in the same direction.
    pub right_same: Option<u64>,
}

/// One recorded state of an obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Time step (multiply by the file's `timeStepSize`).
    pub step: u32,
    /// Centre, m.
    pub x: f64,
    /// Centre, m.
    pub y: f64,
    /// Heading, rad.
    pub orientation: f64,
    /// Speed along the heading, m/s.
    pub velocity: f64,
}

/// A dynamic obstacle: shape and recorded trajectory (initial state first), without gaps.
#[derive(Clone, Debug, PartialEq)]
pub struct Recorded {
    /// Obstacle id.
    pub id: u64,
    /// CommonRoad obstacle type (`car`, `truck`, ...).
    pub kind: String,
    /// Rectangle length, m.
    pub length: f64,
    /// Rectangle width, m.
    pub width: f64,
    /// States at consecutive time steps.
    pub states: Vec<State>,
}

/// A scenario file, as far as the benchmark reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct CommonRoad {
    /// `benchmarkID`, or the file stem when absent.
    pub name: String,
    /// Time step, s.
    pub dt: f64,
    /// The lanelet network.
    pub lanelets: Vec<Lanelet>,
    /// Dynamic obstacles.
    pub obstacles: Vec<Recorded>,
    /// The planning problem's initial state (position, orientation, speed), when present.
    pub planning_start: Option<State>,
}

/// Why a file could not be read. Each names the file and the element.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or decompressed.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not well-formed XML.
    #[error("{file}: malformed XML: {message}")]
    Xml {
        /// The file.
        file: String,
        /// Parser message with position.
        message: String,
    },
    /// An element or attribute is missing or its value cannot be used.
    #[error("{file}: {element}: {problem}")]
    Element {
        /// The file.
        file: String,
        /// Path of the element, e.g. `lanelet 12/leftBound`.
        element: String,
        /// What is wrong.
        problem: String,
    },
    /// A lanelet refers to a lanelet that does not exist.
    #[error("{file}: lanelet {from}: {link} refers to lanelet {reference}, which does not exist")]
    MissingLanelet {
        /// The file.
        file: String,
        /// The lanelet holding the reference.
        from: u64,
        /// `successor`, `predecessor`, `adjacentLeft` or `adjacentRight`.
        link: &'static str,
        /// The missing id.
        reference: u64,
    },
    /// A trajectory skips time steps.
    #[error("{file}: obstacle {obstacle}: trajectory jumps from time step {from} to {to}")]
    TrackGap {
        /// The file.
        file: String,
        /// The obstacle.
        obstacle: u64,
        /// Last step before the gap.
        from: u32,
        /// First step after it.
        to: u32,
    },
}

impl CommonRoad {
    /// Read a file, gzipped or not (told by its first bytes).
    ///
    /// # Errors
    /// [`ReadError`] naming the file and the element.
    pub fn load(path: &Path) -> Result<Self, ReadError> {
        let file = path.display().to_string();
        let io = |source| ReadError::Io {
            file: file.clone(),
            source,
        };
        let bytes = std::fs::read(path).map_err(io)?;
        let text = if bytes.starts_with(&[0x1f, 0x8b]) {
            let mut s = String::new();
            GzDecoder::new(bytes.as_slice())
                .read_to_string(&mut s)
                .map_err(io)?;
            s
        } else {
            String::from_utf8(bytes)
                .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?
        };
        let stem = path
            .file_name()
            .map(|s| {
                s.to_string_lossy()
                    .trim_end_matches(".gz")
                    .trim_end_matches(".xml")
                    .to_owned()
            })
            .unwrap_or_default();
        Self::parse(&text, &file, &stem)
    }

    /// Parse the XML text of a file named `file` (for messages); `stem` names the scenario
    /// when the file has no `benchmarkID`.
    ///
    /// # Errors
    /// [`ReadError`] naming the file and the element.
    pub fn parse(text: &str, file: &str, stem: &str) -> Result<Self, ReadError> {
        let doc = Document::parse(text).map_err(|e| ReadError::Xml {
            file: file.to_owned(),
            message: e.to_string(),
        })?;
        let r = Reader { file };
        let root = doc.root_element();
        if root.tag_name().name() != "commonRoad" {
            return Err(r.err("root", "expected a <commonRoad> element"));
        }
        let dt = match root.attribute("timeStepSize") {
            Some(t) => r.number(t, "commonRoad timeStepSize")?,
            None => return Err(r.err("commonRoad", "no timeStepSize attribute")),
        };
        if !(dt > 0.0 && dt <= 1.0) {
            return Err(r.err("commonRoad timeStepSize", "expected 0 < dt <= 1 s"));
        }
        let name = root
            .attribute("benchmarkID")
            .map_or_else(|| stem.to_owned(), str::to_owned);
        let mut lanelets = Vec::new();
        let mut obstacles = Vec::new();
        let mut planning_start = None;
        for node in root.children().filter(Node::is_element) {
            match node.tag_name().name() {
                "lanelet" => lanelets.push(r.lanelet(node)?),
                // 2020a.
                "dynamicObstacle" => obstacles.push(r.obstacle(node)?),
                // 2018b: one element for all obstacles, with a role.
                "obstacle" if r.text(node, "role").as_deref() == Some("dynamic") => {
                    obstacles.push(r.obstacle(node)?)
                }
                "planningProblem" if planning_start.is_none() => {
                    if let Some(init) = child(node, "initialState") {
                        planning_start = Some(r.state(init, "planningProblem/initialState")?);
                    }
                }
                _ => {}
            }
        }
        check_links(file, &lanelets)?;
        Ok(CommonRoad {
            name,
            dt,
            lanelets,
            obstacles,
            planning_start,
        })
    }
}

fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

fn children<'a, 'i>(node: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

struct Reader<'f> {
    file: &'f str,
}

impl Reader<'_> {
    fn err(&self, element: &str, problem: &str) -> ReadError {
        ReadError::Element {
            file: self.file.to_owned(),
            element: element.to_owned(),
            problem: problem.to_owned(),
        }
    }

    fn number(&self, text: &str, element: &str) -> Result<f64, ReadError> {
        match text.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.err(
                element,
                &format!("expected a finite number, found {text:?}"),
            )),
        }
    }

    fn text(&self, node: Node<'_, '_>, name: &str) -> Option<String> {
        child(node, name)
            .and_then(|c| c.text())
            .map(|t| t.trim().to_owned())
    }

    fn id(&self, node: Node<'_, '_>, what: &str) -> Result<u64, ReadError> {
        node.attribute("id")
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| self.err(what, "no integer id attribute"))
    }

    fn reference(&self, node: Node<'_, '_>, element: &str) -> Result<u64, ReadError> {
        node.attribute("ref")
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| self.err(element, "no integer ref attribute"))
    }

    fn bound(&self, lanelet: Node<'_, '_>, side: &str, at: &str) -> Result<Vec<Point>, ReadError> {
        let element = format!("{at}/{side}");
        let bound = child(lanelet, side).ok_or_else(|| self.err(&element, "missing"))?;
        let mut points = Vec::new();
        for p in children(bound, "point") {
            points.push(self.point(p, &element)?);
        }
        if points.len() < 2 {
            return Err(self.err(&element, "expected at least 2 points"));
        }
        Ok(points)
    }

    fn point(&self, p: Node<'_, '_>, element: &str) -> Result<Point, ReadError> {
        let coord = |c: &str| -> Result<f64, ReadError> {
            let e = format!("{element}/point/{c}");
            let t = self.text(p, c).ok_or_else(|| self.err(&e, "missing"))?;
            self.number(&t, &e)
        };
        Ok((coord("x")?, coord("y")?))
    }

    fn lanelet(&self, node: Node<'_, '_>) -> Result<Lanelet, ReadError> {
        let id = self.id(node, "lanelet")?;
        let at = format!("lanelet {id}");
        let left = self.bound(node, "leftBound", &at)?;
        let right = self.bound(node, "rightBound", &at)?;
        if left.len() != right.len() {
            return Err(self.err(
                &at,
                &format!(
                    "left bound has {} points, right bound {}: expected the same number",
                    left.len(),
                    right.len()
                ),
            ));
        }
        let refs = |name: &str| -> Result<Vec<u64>, ReadError> {
            children(node, name)
                .map(|c| self.reference(c, &format!("{at}/{name}")))
                .collect()
        };
        let same = |name: &str| -> Result<Option<u64>, ReadError> {
            match child(node, name) {
                Some(c) if c.attribute("drivingDir") == Some("same") => {
                    Ok(Some(self.reference(c, &format!("{at}/{name}"))?))
                }
                _ => Ok(None),
            }
        };
        Ok(Lanelet {
            id,
            left,
            right,
            predecessors: refs("predecessor")?,
            successors: refs("successor")?,
            left_same: same("adjacentLeft")?,
            right_same: same("adjacentRight")?,
        })
    }

    /// A state: position as a point or, where the file gives a set (an uncertain
    /// measurement), the centre of its rectangle or circle; orientation and velocity as
    /// `exact` values or the middle of their interval; time as an exact step.
    fn state(&self, node: Node<'_, '_>, at: &str) -> Result<State, ReadError> {
        let pos_at = format!("{at}/position");
        let pos = child(node, "position").ok_or_else(|| self.err(&pos_at, "missing"))?;
        let centre = |shape: &str| child(pos, shape).and_then(|r| child(r, "center"));
        let (x, y) = match child(pos, "point") {
            Some(point) => self.point(point, &pos_at)?,
            None => {
                let c = centre("rectangle")
                    .or_else(|| centre("circle"))
                    .ok_or_else(|| {
                        self.err(
                            &pos_at,
                            "expected a <point>, or a <rectangle> or <circle> with a <center>",
                        )
                    })?;
                let coord = |n: &str| -> Result<f64, ReadError> {
                    let e = format!("{pos_at}/center/{n}");
                    let t = self.text(c, n).ok_or_else(|| self.err(&e, "missing"))?;
                    self.number(&t, &e)
                };
                (coord("x")?, coord("y")?)
            }
        };
        let value = |name: &str| -> Result<f64, ReadError> {
            let e = format!("{at}/{name}");
            let v = child(node, name).ok_or_else(|| self.err(&e, "missing"))?;
            if let Some(t) = self.text(v, "exact") {
                return self.number(&t, &format!("{e}/exact"));
            }
            match (self.text(v, "intervalStart"), self.text(v, "intervalEnd")) {
                (Some(a), Some(b)) => Ok(0.5 * (self.number(&a, &e)? + self.number(&b, &e)?)),
                _ => Err(self.err(&e, "expected <exact> or <intervalStart>/<intervalEnd>")),
            }
        };
        let step = value("time")?;
        if step < 0.0 || step.fract() != 0.0 || step > f64::from(u32::MAX) {
            return Err(self.err(&format!("{at}/time"), "expected a whole time step >= 0"));
        }
        Ok(State {
            step: step as u32,
            x,
            y,
            orientation: value("orientation")?,
            velocity: value("velocity")?,
        })
    }

    fn obstacle(&self, node: Node<'_, '_>) -> Result<Recorded, ReadError> {
        let id = self.id(node, "obstacle")?;
        let at = format!("obstacle {id}");
        let kind = self
            .text(node, "type")
            .unwrap_or_else(|| "unknown".to_owned());
        let rect = child(node, "shape")
            .and_then(|s| child(s, "rectangle"))
            .ok_or_else(|| self.err(&format!("{at}/shape"), "expected a <rectangle>"))?;
        let size = |name: &str| -> Result<f64, ReadError> {
            let e = format!("{at}/shape/rectangle/{name}");
            let t = self
                .text(rect, name)
                .ok_or_else(|| self.err(&e, "missing"))?;
            let v = self.number(&t, &e)?;
            if v > 0.0 && v <= 30.0 {
                Ok(v)
            } else {
                Err(self.err(&e, &format!("expected 0 < {name} <= 30 m, found {v}")))
            }
        };
        let (length, width) = (size("length")?, size("width")?);
        let init = child(node, "initialState")
            .ok_or_else(|| self.err(&format!("{at}/initialState"), "missing"))?;
        let mut states = vec![self.state(init, &format!("{at}/initialState"))?];
        if let Some(traj) = child(node, "trajectory") {
            for (i, s) in children(traj, "state").enumerate() {
                states.push(self.state(s, &format!("{at}/trajectory/state[{i}]"))?);
            }
        }
        for w in states.windows(2) {
            if w[1].step != w[0].step + 1 {
                return Err(ReadError::TrackGap {
                    file: self.file.to_owned(),
                    obstacle: id,
                    from: w[0].step,
                    to: w[1].step,
                });
            }
        }
        Ok(Recorded {
            id,
            kind,
            length,
            width,
            states,
        })
    }
}

fn check_links(file: &str, lanelets: &[Lanelet]) -> Result<(), ReadError> {
    let known: std::collections::HashSet<u64> = lanelets.iter().map(|l| l.id).collect();
    for l in lanelets {
        let links = l
            .predecessors
            .iter()
            .map(|r| ("predecessor", *r))
            .chain(l.successors.iter().map(|r| ("successor", *r)))
            .chain(l.left_same.map(|r| ("adjacentLeft", r)))
            .chain(l.right_same.map(|r| ("adjacentRight", r)));
        for (link, reference) in links {
            if !known.contains(&reference) {
                return Err(ReadError::MissingLanelet {
                    file: file.to_owned(),
                    from: l.id,
                    link,
                    reference,
                });
            }
        }
    }
    Ok(())
}
