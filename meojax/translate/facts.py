"""What a translator is told about the loaded motion, as data: `MotionFacts`.

`MotionFacts.of(motion)` measures the motion once: its length and rate, when the pelvis and the
limbs peak, how far it travels, and which side's limbs do more. A translator that reasons in code
(the offline one) reads the fields; one that reads text (the language model) gets `render()`, the
same facts as a few lines. Nothing reads the text back: rewording `render()` changes what the model
is told, never what the offline translator decides.

Heights are world y in metres; "furthest from body" is the horizontal distance from the pelvis, the
measure `when J furthest_from_body` uses.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["EXTREMA", "Extreme", "FootFacts", "JointFacts", "MotionDescription", "MotionFacts", "PelvisFacts", "Sides"]

EXTREMA = ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "head")
"""The joints whose peaks are measured, in the order they are told."""


@dataclasses.dataclass(frozen=True)
class Extreme:
    """Where a measure of one joint peaks: the frame and the value there (metres)."""

    frame: int
    value: float


@dataclasses.dataclass(frozen=True)
class JointFacts:
    """One limb's peaks."""

    name: str
    highest: Extreme
    """The frame where the joint is highest, and its height (world y)."""
    furthest_from_body: Extreme
    """The frame where it is furthest from the pelvis horizontally, and that distance."""


@dataclasses.dataclass(frozen=True)
class PelvisFacts:
    """The pelvis: the body's height over the motion."""

    highest: Extreme
    """The frame where the pelvis is highest, and its height (world y)."""
    lowest: Extreme
    """The frame where it is lowest, and its height."""
    rise: float
    """How much higher the pelvis is at its highest than at frame 0 (metres; >= 0)."""
    travel: float
    """The horizontal distance between the pelvis at the first and the last frame (metres)."""


@dataclasses.dataclass(frozen=True)
class Sides:
    """Which side's limbs do more, by the measures the actions are found by."""

    legs: str
    """"left" or "right": the side whose ankle rises higher (a kick's leg)."""
    arms: str
    """"left" or "right": the side whose wrist reaches further from the body (a punch's arm).

    Both compare the peaks to the centimetre, as `MotionFacts.render` tells them; a tie is "right"."""
    back: str = "left"
    """"left" or "right": the back foot, the one whose ankle is further behind the pelvis along the body's
    forward axis on average over the motion (a boxer's rear foot); a tie within 2 cm is "left"."""


@dataclasses.dataclass(frozen=True)
class FootFacts:
    """Where one foot is on the floor (`constraints.moments.foot_contacts`, the rule `when F lands`
    reads)."""

    side: str
    planted: tuple[tuple[int, int], ...]
    """The stretches of frames (first, last) on which the foot is planted, in order."""

    @property
    def landings(self) -> tuple[int, ...]:
        """The frames the foot lands on (`when F lands`): each planted stretch's first, but frame 0."""
        return tuple(a for a, _ in self.planted if a > 0)

    @property
    def lifts(self) -> tuple[int, ...]:
        """The frames the foot leaves the floor on (`when F lifts`)."""
        return tuple(b + 1 for _, b in self.planted if b + 1 < self._frames)

    _frames: int = dataclasses.field(default=0, repr=False)


@dataclasses.dataclass(frozen=True)
class MotionFacts:
    """The loaded motion, measured once for a translator (see the module docstring)."""

    frames: int
    fps: float
    pelvis: PelvisFacts
    joints: tuple[JointFacts, ...]
    """The peaks of each joint of `EXTREMA`, in that order."""
    sides: Sides
    feet: tuple[FootFacts, ...] = ()
    """The left foot's plants, then the right's."""

    def foot(self, side: str) -> FootFacts | None:
        return next((f for f in self.feet if f.side == side), None)

    @property
    def duration(self) -> float:
        """Seconds: frames / fps."""
        return self.frames / self.fps

    @property
    def last_frame(self) -> int:
        return self.frames - 1

    def joint(self, name: str) -> JointFacts:
        """The peaks of joint `name` (one of `EXTREMA`); KeyError for another."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"no facts for joint {name!r}; there are {', '.join(j.name for j in self.joints)}")

    @staticmethod
    def of(motion) -> "MotionFacts":
        """Measure `motion` (NumPy forward kinematics: no compile per clip length)."""
        from ..constraints.moments import foot_contacts, stretches
        from ..kinematics.reference import motion_positions
        from ..motion import body_axes_from_positions
        from ..skeleton import JOINTS

        P = motion_positions(motion)
        T = int(P.shape[0])
        pelvis = P[:, JOINTS.index("pelvis")]
        top, bottom = int(np.argmax(pelvis[:, 1])), int(np.argmin(pelvis[:, 1]))
        joints = []
        for name in EXTREMA:
            p = P[:, JOINTS.index(name)]
            reach = np.linalg.norm((p - pelvis)[:, [0, 2]], axis=-1)
            hi, far = int(np.argmax(p[:, 1])), int(np.argmax(reach))
            joints.append(JointFacts(name, Extreme(hi, float(p[hi, 1])), Extreme(far, float(reach[far]))))
        by_name = {j.name: j for j in joints}

        forward = body_axes_from_positions(P)[0]
        behind = {s: float(np.mean(np.sum((P[:, JOINTS.index(f"{s}_ankle")] - pelvis) * forward, axis=-1)))
                  for s in ("left", "right")}

        def more(measure: str, joint: str) -> str:
            # compared to the centimetre, as `render` tells them: a mirrored motion (the walk) is
            # a tie, which goes to the right, not to whichever side float noise favours
            left, right = (round(getattr(by_name[f"{s}_{joint}"], measure).value, 2) for s in ("left", "right"))
            return "left" if left > right else "right"

        return MotionFacts(
            frames=T,
            fps=float(motion.fps),
            pelvis=PelvisFacts(
                highest=Extreme(top, float(pelvis[top, 1])),
                lowest=Extreme(bottom, float(pelvis[bottom, 1])),
                rise=float(pelvis[top, 1] - pelvis[0, 1]),
                travel=float(np.linalg.norm((pelvis[-1] - pelvis[0])[[0, 2]])),
            ),
            joints=tuple(joints),
            sides=Sides(legs=more("highest", "ankle"), arms=more("furthest_from_body", "wrist"),
                        back="right" if behind["right"] < behind["left"] - 0.02 else "left"),
            feet=tuple(FootFacts(side, tuple(stretches(foot_contacts(P, f"{side}_ankle", motion.fps))), T)
                       for side in ("left", "right")),
        )

    def render(self) -> str:
        """The facts as the lines a language model reads (the `motion_context` of a request)."""
        T, p = self.frames, self.pelvis
        lines = [f"{T} frames at {self.fps:g} fps ({T / self.fps:.2f} s); frames 0 to {T - 1}.",
                 f"pelvis highest at frame {p.highest.frame} ({p.rise:+.2f} m from frame 0), "
                 f"lowest at frame {p.lowest.frame}."]
        for j in self.joints:
            lines.append(f"{j.name} highest at frame {j.highest.frame} ({j.highest.value:.2f} m), furthest from body at "
                         f"frame {j.furthest_from_body.frame} ({j.furthest_from_body.value:.2f} m).")
        lines.append(f"the pelvis travels {p.travel:.2f} m horizontally.")
        for f in self.feet:
            planted = ", ".join(f"{a}-{b}" for a, b in f.planted) or "none"
            lines.append(f"the {f.side} foot is planted on frames {planted}.")
        lines.append(f"the {self.sides.back} foot is the back foot (further behind the pelvis on average).")
        return "\n".join(lines)


class MotionDescription(str):
    """`MotionFacts.render()`'s text, carrying the facts it was rendered from (`.facts`).

    What `describe_motion` returns: usable wherever the text is (printing, a prompt, a request's
    `motion_context`), and a `TranslationRequest` given it takes its `motion_facts` from it, so a
    request built as `TranslationRequest(..., describe_motion(motion))` carries the facts too.
    """

    facts: MotionFacts

    def __new__(cls, facts: MotionFacts) -> "MotionDescription":
        text = super().__new__(cls, facts.render())
        text.facts = facts
        return text

    def __reduce__(self):
        return MotionDescription, (self.facts,)
