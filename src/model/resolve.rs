//! Where a URDF `<mesh filename>` is on disk.
//!
//! Three forms are read:
//!
//! - `package://NAME/rest`: `rest` inside the package `NAME`, looked for
//!   1. in each folder of `ROS_PACKAGE_PATH`, then
//!   2. in each folder of the scenario's `robot.package_paths`
//!      ([`PackagePaths`]) — in both, a package is a folder named `NAME`
//!      directly inside the folder, or any folder below it holding a
//!      `package.xml` whose `<name>` is `NAME` — and then
//!   3. in the folders above the URDF file: the first one named `NAME` (or
//!      holding a `package.xml` naming it);
//! - `file://PATH`: the path (an absolute one as `file:///abs/mesh.stl`);
//! - anything else without a scheme: a path, relative to the URDF file's
//!   folder (to the working directory for URDF text without a file).
//!
//! The first place holding the file wins; when none does, the answer lists
//! every place looked ([`Unresolved::NotFound`]). Nothing here fails a model
//! load: a run without rendering never needs visual meshes.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The folders `package://` URIs are looked up in, in search order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PackagePaths {
    /// The folders of `ROS_PACKAGE_PATH`, in order (searched first).
    pub ros_package_path: Vec<PathBuf>,
    /// More folders (the scenario's `robot.package_paths`), searched next.
    pub extra: Vec<PathBuf>,
}

impl PackagePaths {
    /// From a `ROS_PACKAGE_PATH` value (folders separated by `:`, `;` on
    /// Windows; empty entries skipped) and `extra` folders.
    pub fn new(ros_package_path: Option<&str>, extra: Vec<PathBuf>) -> Self {
        Self {
            ros_package_path: ros_package_path.map(split).unwrap_or_default(),
            extra: extra
                .into_iter()
                .filter(|p| !p.as_os_str().is_empty())
                .collect(),
        }
    }

    /// From this process's `ROS_PACKAGE_PATH` (unset: none) and `extra`.
    pub fn from_env(extra: Vec<PathBuf>) -> Self {
        let mut paths = Self::new(None, extra);
        if let Some(v) = std::env::var_os("ROS_PACKAGE_PATH") {
            paths.ros_package_path = split(&v);
        }
        paths
    }

    /// The file `filename` (a URDF `<mesh filename>`) names, for a URDF in
    /// folder `urdf_dir` (`None`: URDF text without a file; relative paths
    /// are then taken from the working directory).
    pub fn resolve(&self, filename: &str, urdf_dir: Option<&Path>) -> Result<PathBuf, Unresolved> {
        Resolver::new(self, urdf_dir).resolve(filename)
    }
}

/// Where the folder of one [`Looked`] place came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Via {
    /// A folder of `ROS_PACKAGE_PATH`.
    RosPackagePath,
    /// A folder of `robot.package_paths`.
    PackagePaths,
    /// The folders above the URDF file.
    AboveUrdf,
    /// The URDF file's folder (a relative filename).
    UrdfFolder,
    /// The working directory (a relative filename in URDF text without a file).
    WorkingDirectory,
    /// The path as written (absolute, or a `file://` URI).
    AsWritten,
}

impl fmt::Display for Via {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Via::RosPackagePath => "ROS_PACKAGE_PATH",
            Via::PackagePaths => "robot.package_paths",
            Via::AboveUrdf => "above the URDF",
            Via::UrdfFolder => "the URDF's folder",
            Via::WorkingDirectory => "the working directory",
            Via::AsWritten => "as written",
        })
    }
}

/// One place a mesh file was looked for and not found.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Looked {
    /// A search folder that holds no package of that name (for
    /// [`Via::AboveUrdf`]: the URDF's folder, none of whose ancestors is it).
    NoPackage {
        /// Where the folder came from.
        via: Via,
        /// The folder.
        folder: PathBuf,
        /// The package looked for.
        package: String,
    },
    /// A file that does not exist.
    NoFile {
        /// Where its folder came from.
        via: Via,
        /// The path checked.
        path: PathBuf,
    },
}

impl Looked {
    /// The folder or file checked.
    pub fn path(&self) -> &Path {
        match self {
            Looked::NoPackage { folder, .. } => folder,
            Looked::NoFile { path, .. } => path,
        }
    }
}

impl fmt::Display for Looked {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Looked::NoPackage {
                via: Via::AboveUrdf,
                folder,
                package,
            } => write!(
                f,
                "{} and the folders above it: none is named `{package}` or holds a package.xml naming it",
                folder.display()
            ),
            Looked::NoPackage {
                via,
                folder,
                package,
            } => write!(f, "{} ({via}): no package `{package}`", folder.display()),
            Looked::NoFile { via, path } => write!(f, "{} ({via}): no such file", path.display()),
        }
    }
}

/// The folders of a `ROS_PACKAGE_PATH` value, empty entries left out.
fn split(value: impl AsRef<std::ffi::OsStr>) -> Vec<PathBuf> {
    std::env::split_paths(&value)
        .filter(|p| !p.as_os_str().is_empty())
        .collect()
}

/// Why a mesh filename names no file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Unresolved {
    /// The file is in none of the places looked.
    #[error("not found; looked in: {}", looked.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    NotFound {
        /// Every place looked, in search order.
        looked: Vec<Looked>,
    },
    /// Not a form adpsim reads (`http://…`, `package://` without a name).
    #[error("{reason}")]
    BadUri {
        /// What is wrong with it.
        reason: String,
    },
}

impl Unresolved {
    /// Every place looked (empty for [`Unresolved::BadUri`]).
    pub fn looked(&self) -> &[Looked] {
        match self {
            Unresolved::NotFound { looked } => looked,
            Unresolved::BadUri { .. } => &[],
        }
    }
}

/// Deepest folder below a search folder that is crawled for `package.xml`.
const MAX_CRAWL_DEPTH: usize = 8;
/// Most folders crawled below one search folder.
const MAX_CRAWL_FOLDERS: usize = 20_000;

/// Resolves the mesh filenames of one URDF, crawling each search folder for
/// its packages once.
pub(crate) struct Resolver<'a> {
    packages: &'a PackagePaths,
    urdf_dir: Option<PathBuf>,
    /// Per search folder: the packages below it that declare their name in
    /// a `package.xml`, `(name, folder)`, in crawl order.
    crawled: RefCell<HashMap<PathBuf, Vec<(String, PathBuf)>>>,
}

impl<'a> Resolver<'a> {
    /// For a URDF in `urdf_dir` (`None`: text without a file).
    pub fn new(packages: &'a PackagePaths, urdf_dir: Option<&Path>) -> Self {
        Self {
            packages,
            urdf_dir: urdf_dir.map(|d| {
                // An empty parent (`robot.urdf`) is the working directory.
                let d = if d.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    d
                };
                std::path::absolute(d).unwrap_or_else(|_| d.to_path_buf())
            }),
            crawled: RefCell::new(HashMap::new()),
        }
    }

    /// The file `filename` names.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, Unresolved> {
        let bad = |reason: String| Err(Unresolved::BadUri { reason });
        if let Some(rest) = filename.strip_prefix("package://") {
            let Some((name, inner)) = rest.split_once('/') else {
                return bad(format!(
                    "`{filename}` names no file inside the package (expected package://NAME/path)"
                ));
            };
            let inner = inner.trim_start_matches('/');
            if name.is_empty() || inner.is_empty() {
                return bad(format!(
                    "`{filename}` is not of the form package://NAME/path"
                ));
            }
            return self.in_package(name, Path::new(inner));
        }
        let path = match filename.strip_prefix("file://") {
            Some(p) => p,
            None if filename.contains("://") => {
                return bad(format!(
                    "`{filename}`: only package://, file:// and plain paths are read"
                ))
            }
            None => filename,
        };
        if path.is_empty() {
            return bad("the mesh filename is empty".into());
        }
        let path = Path::new(path);
        let (via, candidate) = if path.is_absolute() {
            (Via::AsWritten, path.to_path_buf())
        } else {
            match &self.urdf_dir {
                Some(d) => (Via::UrdfFolder, d.join(path)),
                None => (Via::WorkingDirectory, path.to_path_buf()),
            }
        };
        if candidate.is_file() {
            Ok(candidate)
        } else {
            Err(Unresolved::NotFound {
                looked: vec![Looked::NoFile {
                    via,
                    path: candidate,
                }],
            })
        }
    }

    /// `inner` inside the first package `name` that holds it.
    fn in_package(&self, name: &str, inner: &Path) -> Result<PathBuf, Unresolved> {
        let mut looked = Vec::new();
        let search = self
            .packages
            .ros_package_path
            .iter()
            .map(|d| (Via::RosPackagePath, d))
            .chain(self.packages.extra.iter().map(|d| (Via::PackagePaths, d)));
        for (via, folder) in search {
            let roots = self.packages_below(folder, name);
            if roots.is_empty() {
                looked.push(Looked::NoPackage {
                    via,
                    folder: folder.clone(),
                    package: name.to_string(),
                });
            }
            for root in roots {
                let candidate = root.join(inner);
                if candidate.is_file() {
                    return Ok(candidate);
                }
                looked.push(Looked::NoFile {
                    via,
                    path: candidate,
                });
            }
        }
        if let Some(dir) = &self.urdf_dir {
            let above = dir.ancestors().find(|a| {
                a.file_name().is_some_and(|n| n == name)
                    || package_name(a).is_some_and(|n| n == name)
            });
            match above {
                Some(root) => {
                    let candidate = root.join(inner);
                    if candidate.is_file() {
                        return Ok(candidate);
                    }
                    looked.push(Looked::NoFile {
                        via: Via::AboveUrdf,
                        path: candidate,
                    });
                }
                None => looked.push(Looked::NoPackage {
                    via: Via::AboveUrdf,
                    folder: dir.clone(),
                    package: name.to_string(),
                }),
            }
        }
        Err(Unresolved::NotFound { looked })
    }

    /// The folders of package `name` in search folder `folder`: `folder/name`
    /// if it is a folder, then every folder below `folder` whose
    /// `package.xml` names `name`.
    fn packages_below(&self, folder: &Path, name: &str) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let direct = folder.join(name);
        if direct.is_dir() {
            out.push(direct.clone());
        }
        let mut crawled = self.crawled.borrow_mut();
        let declared = crawled
            .entry(folder.to_path_buf())
            .or_insert_with(|| crawl(folder));
        for (n, dir) in declared.iter() {
            if n == name && *dir != direct {
                out.push(dir.clone());
            }
        }
        out
    }
}

/// The `<name>` of the `package.xml` in `dir`, if there is a readable one.
fn package_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let root = doc.root_element();
    if root.tag_name().name() != "package" {
        return None;
    }
    let name = root
        .children()
        .find(|c| c.is_element() && c.tag_name().name() == "name")?
        .text()?
        .trim();
    (!name.is_empty()).then(|| name.to_string())
}

/// Every package below `root` (and `root` itself) that names itself in a
/// `package.xml`, breadth first, folders in name order. As ROS does, it does
/// not look inside a package for more, and skips hidden folders and those
/// marked `CATKIN_IGNORE`, `COLCON_IGNORE` or `AMENT_IGNORE`; it stops at
/// [`MAX_CRAWL_DEPTH`] levels and [`MAX_CRAWL_FOLDERS`] folders.
fn crawl(root: &Path) -> Vec<(String, PathBuf)> {
    let mut found = Vec::new();
    let mut level = vec![root.to_path_buf()];
    let mut seen = 0usize;
    for _ in 0..=MAX_CRAWL_DEPTH {
        let mut next = Vec::new();
        for dir in level {
            seen += 1;
            if seen > MAX_CRAWL_FOLDERS {
                return found;
            }
            if ["CATKIN_IGNORE", "COLCON_IGNORE", "AMENT_IGNORE"]
                .iter()
                .any(|m| dir.join(m).exists())
            {
                continue;
            }
            if dir.join("package.xml").is_file() {
                if let Some(name) = package_name(&dir) {
                    found.push((name, dir));
                }
                continue;
            }
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            let mut children: Vec<PathBuf> = entries
                .filter_map(Result::ok)
                .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect();
            children.sort();
            next.extend(children);
        }
        if next.is_empty() {
            break;
        }
        level = next;
    }
    found
}
