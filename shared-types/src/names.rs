//! The names of a small enum, in one place: `name()`, `Display` and
//! `FromStr` of an enum of unit variants, each with one name (what flags,
//! files and messages show) and any aliases it is also read under.
//!
//! A name that is not one is refused in one line that lists the names:
//! "`fast` is not a mode (expected lockstep or realtime)".

/// `named!(pub Mode, "a mode", { Lockstep => "lockstep", Realtime =>
/// "realtime" | "real-time" })`: the names of `Mode`; `name()` has the
/// visibility given first.
macro_rules! named {
    ($vis:vis $ty:ident, $what:literal, {
        $($var:ident => $name:literal $(| $alias:literal)*),+ $(,)?
    }) => {
        impl $ty {
            /// Its name in flags, files and messages.
            $vis fn name(self) -> &'static str {
                match self {
                    $($ty::$var => $name,)+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($name $(| $alias)* => Ok($ty::$var),)+
                    _ => Err($crate::names::refusal(s, $what, &[$($name),+])),
                }
            }
        }
    };
}
pub(crate) use named;

/// "`s` is not WHAT (expected a, b or c)".
pub(crate) fn refusal(s: &str, what: &str, names: &[&str]) -> String {
    let list = match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    };
    format!(
        "`{}` is not {what} (expected {list})",
        crate::text::one_line(s)
    )
}

#[cfg(test)]
mod tests {
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Colour {
        Red,
        Green,
        Blue,
    }
    super::named!(Colour, "a colour", { Red => "red" | "r", Green => "green", Blue => "blue" });

    #[test]
    fn names_aliases_and_the_refusal() {
        assert_eq!(Colour::Green.to_string(), "green");
        assert_eq!("r".parse::<Colour>(), Ok(Colour::Red));
        assert_eq!("blue".parse::<Colour>(), Ok(Colour::Blue));
        assert_eq!(
            "pink\n".parse::<Colour>(),
            Err("`pink\\n` is not a colour (expected red, green or blue)".to_string())
        );
    }
}
