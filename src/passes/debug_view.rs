//! Debug views: one of an object's textures drawn over the whole frame instead of the
//! eye's view (`glsl/debug_view.frag`), so that the paper's steps can be watched. The
//! camera pass draws it last, into the frame image, labelled `debug view: <object> <map>`.

/// Which texture a debug view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugMap {
    /// Normalised depth z' along the refracted viewing ray (step 1).
    Depth,
    /// `I_d = rgb * a` (step 1).
    Diffuse,
    /// `I_c`, tone-mapped with the frame's fixed exposure (step 2).
    Caustic,
    /// `I_o = I_c * I_d + I_a`, tone-mapped (step 3).
    Shaded,
}

impl DebugMap {
    pub const ALL: [DebugMap; 4] = [Self::Depth, Self::Diffuse, Self::Caustic, Self::Shaded];

    pub fn name(self) -> &'static str {
        match self {
            Self::Depth => "depth texture",
            Self::Diffuse => "diffuse map",
            Self::Caustic => "caustic map",
            Self::Shaded => "shaded map",
        }
    }

    /// The word `--view` takes.
    pub fn word(self) -> &'static str {
        match self {
            Self::Depth => "depth",
            Self::Diffuse => "diffuse",
            Self::Caustic => "caustic",
            Self::Shaded => "shaded",
        }
    }

    /// What `glsl/debug_view.frag` switches on.
    pub fn index(self) -> u32 {
        Self::ALL.iter().position(|m| *m == self).unwrap_or(0) as u32
    }
}

/// A debug view: map `map` of object `object` (an index into the scene's objects).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DebugView {
    pub object: u32,
    pub map: DebugMap,
}

/// Parses `MAP[:OBJECT]` (`caustic:teapot`, `depth`), `OBJECT` naming one of `names`
/// (the first when left out); `frame` is the normal frame (`None`).
pub fn parse_view(text: &str, names: &[String]) -> Result<Option<DebugView>, String> {
    let (word, object) = match text.split_once(':') {
        Some((w, o)) => (w.trim(), Some(o.trim())),
        None => (text.trim(), None),
    };
    if word == "frame" && object.is_none() {
        return Ok(None);
    }
    let map = DebugMap::ALL
        .into_iter()
        .find(|m| m.word() == word)
        .ok_or_else(|| {
            format!("unknown view \"{word}\" (frame, depth, diffuse, caustic or shaded)")
        })?;
    let object = match object {
        None => 0,
        Some(o) => names.iter().position(|n| n == o).ok_or_else(|| {
            format!(
                "no object \"{o}\" in the scene (objects: {})",
                names.join(", ")
            )
        })?,
    };
    if names.is_empty() {
        return Err("the scene has no objects to show the textures of".into());
    }
    Ok(Some(DebugView {
        object: object as u32,
        map,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_parse() {
        let names = vec!["pool".to_string(), "teapot".to_string()];
        assert_eq!(parse_view("frame", &names), Ok(None));
        assert_eq!(
            parse_view("caustic:teapot", &names),
            Ok(Some(DebugView {
                object: 1,
                map: DebugMap::Caustic
            }))
        );
        assert_eq!(
            parse_view("depth", &names),
            Ok(Some(DebugView {
                object: 0,
                map: DebugMap::Depth
            }))
        );
        assert!(parse_view("caustic:kettle", &names).is_err());
        assert!(parse_view("normals", &names).is_err());
        assert!(parse_view("shaded", &[]).is_err());
    }
}
