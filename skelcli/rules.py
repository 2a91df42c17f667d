"""The rule catalogue: one table, the single source of codes, names, severities and
messages (the table of docs/rules.md and SARIF's ``tool.driver.rules`` are generated from it)."""

from __future__ import annotations

from dataclasses import dataclass

SEVERITIES = ("info", "warning", "error")  # ascending
RANK = {s: i for i, s in enumerate(SEVERITIES)}


@dataclass(frozen=True)
class Rule:
    code: str
    name: str
    severity: str
    message: str  # str.format template
    gltf_validator: str | None
    description: str
    threshold: str = ""  # the default noise threshold, in the rule's own unit ("" = none)
    limit: float | None = None  # its number (``--tolerance`` replaces it); None: no threshold
    sized: bool = False  # findings carry a displacement; below VISIBLE they are info
    fix: str | None = None  # the `skelcli fix` repair ("--flag" where it must be asked for)

    @property
    def fixable(self) -> bool:
        return self.fix is not None

    @property
    def auto_fixable(self) -> bool:
        """Fixed by plain `skelcli fix` (no option needed)."""
        return self.fix is not None and not self.fix.startswith("--")


# The rules `skelcli fix` repairs (commands/fix), and how.
FIXES = {
    "SK206": "normalise-rotations",
    "SK305": "--recompute-ibm | --rest-from-bind",
    "SK308": "remove-duplicate-joints",
    "SK503": "normalise-weights",
    "SK601": "normalise-rotation-keys",
    "SK608": "sign-continuous-rotation-keys",
    "SK610": "sign-continuous-cubic-keys",
    "SK611": "repack-animation-accessors",
    "SK801": "add-closing-key",
}


def _r(
    code,
    name,
    severity,
    message,
    validator,
    description,
    threshold: str = "",
    limit: float | None = None,
    sized: bool = False,
) -> Rule:
    return Rule(
        code,
        name,
        severity,
        message,
        validator,
        description,
        threshold,
        limit,
        sized,
        FIXES.get(code),
    )


def _m(code, name, severity, message, description, threshold: str, limit: float) -> Rule:
    """A motion rule: sized, with a threshold, no glTF-Validator code."""
    return _r(code, name, severity, message, None, description, threshold, limit, sized=True)


# Default thresholds (see benchmarks/noise.py and docs/rules.md, "How they were chosen"):
# clean float32 exports reach 2e-5 (scale ratios, IBM shear, animated world shear); 1e-4 sits 5x
# above that and, on a 2 m character, moves a vertex by at most 0.2 mm.
FRAME = 1e-4
BIND = 1e-4
EXACT = 1e-5  # quantities float32 stores exactly (last rows, identity transforms)
UNIT = 5e-4  # quaternion length: transforms.UNIT_TOL (not imported: `skelcli rules` needs no numpy)
# Severity of sized findings: a displacement below this fraction of the skeleton's extent is
# info (about a pixel when the character fills a 1080-pixel-high view), from it the rule's own.
VISIBLE = 1e-3
# Visibility floor: a sized finding whose displacement is below this fraction of the skeleton's
# extent is not reported at all (with the default thresholds). float32 noise in the frames of
# clean exports (up to 2e-5 in shear and scale ratio, BENCHMARKS.md; animated shears of 1e-4 at
# worst) moves vertices by 1e-6 to 1.5e-5 of the extent (Godot's Mannequiny: eight SK213 shears of
# ~1e-4, 2 to 25 micrometres on a 1.8 m character); 1e-4 is 0.18 mm there, a tenth of a pixel when
# the character fills a 1080-pixel-high view, and 500 times below the smallest real defect the
# project knows of (5.5e-2: Mannequiny's sheared calves; the planted fixtures/lint ones are 6e-2
# to 9e-2). A threshold the user sets (--tolerance, `tolerance` or `thresholds` in the
# configuration) turns the floor off for the rules it covers: everything above that threshold is
# reported.
FLOOR = 1e-4
TILT = "; moves its end by {disp:.3g} units ({frac:.2g} of the body height){more}"
ASYM = "; {disp:.3g} units further ({frac:.2g} of the body height)"
MOVE = "; {disp:.3g} units ({frac:.2g} of the body height)"
SIZE = "; moves the mesh by up to {disp:.3g} units ({frac:.2g} of the skeleton's extent)"


# -- motion (SK8xx), as `skelcli motion` measures: H = the rest height; contracts: [tool.skelcli.clips]
# (code, name, severity, message, description, threshold, limit)
# fmt: off
_MOTION = (
    ("SK801", "loop-seam", "warning",
     "{clip} does not loop: the last pose is {angle:.3g}° and {pos:.3g} of the body height from the first "
     "(at {joint}){hint}" + MOVE,
     "Contract `loop`: the pose at the last key must equal the first (rotation channels within 2°, joint "
     "positions within 0.01 H after the root's travel); an end pose about one key step short is a missing "
     "closing key.", "> 2° or > 0.01 H", 0.01),
    ("SK802", "in-place-drift", "warning",
     "{clip} should stay in place: {root} drifts {drift:.3g} of the body height from its start" + MOVE,
     "Contract `in-place = true`: the hips' largest horizontal distance from their start.",
     "drift > 0.05 H", 0.05),
    ("SK803", "foot-slide", "warning",
     "{clip}: the {side} foot slides in {skate:.0%} of the frame steps, {share:.0%} of its contact{more}" + MOVE,
     "Contract `in-place = false` (root motion): a foot skates (in contact, within 0.03 H of its standing "
     "height, moving faster than 0.3 H/s) for more than half the time it is in contact.",
     "skate > 0.5 × contact", 0.5),
    ("SK804", "root-speed", "warning",
     "{clip}: the root moves at {speed} where the contract says {want} ({off:+.0%})" + MOVE,
     "Contract `speed` (m/s, or \"1.9H\" in rest heights per second): the root's travel over the clip's "
     "duration.", "|speed / contract − 1| > 10 %", 0.1),
    ("SK805", "floor-penetration", "warning",
     "{clip}: the {side} foot ({joint}) goes {depth:.3g} of the body height below its standing height" + MOVE,
     "Where the feet are known (a humanoid map with both legs): a foot joint below the lower of both sides' "
     "rest heights, while the other foot is on the floor (within 0.1 H: a ladder or a ledge has none).",
     "depth > 0.03 H", 0.03),
    ("SK806", "bone-stretch", "info",
     "{clip}: bone {joint} stretches to {ratio:.4g}× its rest length" + MOVE,
     "Where the feet are known: a humanoid bone's distance to its parent joint (hips excluded) changes by "
     "more than 2 %. Info: squash and stretch and stretchy IK legs are deliberate in game rigs.",
     "|length / rest − 1| > 2 %", 0.02),
)
# fmt: on


RULES: tuple[Rule, ...] = (
    # -- files and data
    _r(
        "SK000",
        "unreadable-file",
        "error",
        "{detail}",
        None,
        "The file cannot be read or parsed as glTF (I/O error, bad GLB container, invalid JSON).",
    ),
    _r(
        "SK001",
        "internal-error",
        "error",
        "check '{family}' failed: {detail}",
        None,
        "A rule family hit an unexpected condition; the other families still ran.",
    ),
    _r(
        "SK002",
        "invalid-data",
        "error",
        "{detail}",
        None,
        "An accessor, bufferView or buffer a rule needs cannot be decoded (out of bounds, missing file...).",
    ),
    _r(
        "SK003",
        "data-not-decoded",
        "info",
        "{detail}; the skin-weight rules (SK5xx) did not run on it",
        None,
        "Compressed data skelcli decodes only with an optional package (KHR_draco_mesh_compression: "
        "`pip install 'skelcli[draco]'`): the rules that need it did not run, and say so.",
    ),
    # -- structure
    _r(
        "SK101",
        "unresolved-reference",
        "error",
        "{what} index {value} out of range ({count})",
        "UNRESOLVED_REFERENCE",
        "An index points past the end of its array (node, mesh, skin, accessor...).",
    ),
    _r(
        "SK102",
        "type-mismatch",
        "error",
        "expected {expected}, got {got}",
        "TYPE_MISMATCH",
        "A property has the wrong JSON type (string for an index, object for an array...).",
    ),
    _r(
        "SK103",
        "node-loop",
        "error",
        "{node} is part of a node loop",
        "NODE_LOOP",
        "A node is its own ancestor.",
    ),
    _r(
        "SK104",
        "node-parent-override",
        "error",
        "{node} already has parent {old}; node {new} lists it too",
        "NODE_PARENT_OVERRIDE",
        "A node is listed as a child of two nodes.",
    ),
    _r(
        "SK105",
        "scene-non-root-node",
        "error",
        "scene lists {node}, which has parent {parent}",
        "SCENE_NON_ROOT_NODE",
        "A scene lists a node that is not a root of the node graph.",
    ),
    _r(
        "SK106",
        "node-matrix-trs",
        "error",
        "{node} has both 'matrix' and {trs}",
        "NODE_MATRIX_TRS",
        "A node defines both `matrix` and translation/rotation/scale.",
    ),
    _r(
        "SK107",
        "hierarchy-too-deep",
        "warning",
        "{node} is at depth {depth} (limit max-depth = {limit})",
        None,
        "The node hierarchy is deeper than `max-depth` (default 64).",
    ),
    _r(
        "SK108",
        "image-uri-not-local",
        "warning",
        "image URI is never read: {detail}",
        None,
        "An image URI is remote, uses a scheme other than data:, or leaves the asset's folder: portable "
        "engines will not load it (skelcli never reads images; such buffer URIs are SK002).",
    ),
    _r(
        "SK109",
        "unsupported-required-extension",
        "error",
        "required extension {ext} is not supported: its numbers could be read wrong",
        None,
        "`extensionsRequired` names an extension skelcli does not implement and that can change a skeleton "
        "(extensions that cannot, such as texture and material ones, pass).",
    ),
    _r(
        "SK110",
        "unsupported-version",
        "error",
        "asset.version is {version}, expected 2.x",
        None,
        "The file is not glTF 2.x (`asset.version` missing, or glTF 1.0).",
    ),
    # -- local frames
    _r(
        "SK201",
        "local-non-finite",
        "error",
        "expected finite numbers, element {k} is {value}",
        None,
        "A node's matrix/translation/rotation/scale holds NaN, infinity or a number no float holds.",
    ),
    _r(
        "SK202",
        "local-shear",
        "error",
        "{node} matrix basis is not orthogonal (shear {value:.3g})",
        "NODE_MATRIX_NON_TRS",
        "A node `matrix` has non-orthogonal basis columns: it cannot be written as TRS.",
        threshold="shear > 1e-4 (|cos| between basis columns)",
        limit=FRAME,
    ),
    _r(
        "SK203",
        "local-scale",
        "info",
        "{node} local frame is scaled ({scale})",
        None,
        "A node's basis columns are not unit length (its frame is scaled).",
        threshold="|scale − 1| > 1e-4",
        limit=FRAME,
    ),
    _r(
        "SK204",
        "joint-non-uniform-scale",
        "warning",
        "joint {node} has non-uniform scale {scale} and rotating descendants (their world frames shear)"
        + SIZE,
        None,
        "Non-uniform scale on a joint whose descendants rotate: the world frames below it shear.",
        threshold="|scale ratio − 1| > 1e-4 (largest / smallest axis)",
        limit=FRAME,
        sized=True,
    ),
    _r(
        "SK205",
        "local-mirror",
        "warning",
        "{node} local frame is mirrored (determinant {det:.3g}){why}",
        None,
        "A node's local frame is left-handed (negative determinant). A warning on joints and on nodes "
        "above a joint or a skinned mesh (the skeleton's frames flip); info elsewhere: a mirrored prop "
        "is valid glTF and renders as its author saw it.",
    ),
    _r(
        "SK206",
        "rotation-non-unit",
        "error",
        "{node} rotation quaternion has length {length:.6g}",
        "ROTATION_NON_UNIT",
        "A node `rotation` is not a unit quaternion.",
        threshold="|length − 1| > 5e-4",
        limit=UNIT,
    ),
    _r(
        "SK207",
        "matrix-not-affine",
        "error",
        "{node} matrix last row is {row}, expected [0, 0, 0, 1]",
        "NODE_MATRIX_NON_TRS",
        "A node `matrix` is projective (last row not 0 0 0 1).",
        threshold="|last row − (0, 0, 0, 1)| > 1e-5",
        limit=EXACT,
    ),
    # -- world frames
    _r(
        "SK210",
        "world-non-finite",
        "error",
        "joint {node} world transform is NaN/Inf {when}",
        None,
        "Forward kinematics gives a non-finite world transform for a joint.",
    ),
    _r(
        "SK211",
        "world-shear",
        "warning",
        "joint {node} world frame is sheared (shear {value:.3g}) {when}{more}" + SIZE,
        None,
        "A joint's world frame at rest is not orthogonal (non-uniform scale above a rotation).",
        threshold="shear > 1e-4 (|cos| between world basis columns)",
        limit=FRAME,
        sized=True,
    ),
    _r(
        "SK212",
        "world-mirror",
        "warning",
        "joint {node} world frame is mirrored {when}{more}",
        None,
        "A joint's world frame at rest is left-handed.",
    ),
    _r(
        "SK213",
        "animated-world-shear",
        "warning",
        "joint {node} world frame shears (shear {value:.3g}) {when}{more}" + SIZE,
        None,
        "A joint's world frame shears at some keyframe of an animation (not at rest).",
        threshold="shear > 1e-4 (|cos| between world basis columns)",
        limit=FRAME,
        sized=True,
    ),
    _r(
        "SK214",
        "animated-world-mirror",
        "warning",
        "joint {node} world frame is mirrored {when}{more}",
        None,
        "A joint's world frame becomes left-handed at some keyframe of an animation (not at rest).",
    ),
    # -- skins
    _r(
        "SK301",
        "ibm-invalid-last-row",
        "error",
        "inverse bind matrix {k} (joint {node}) last row is {row}",
        "ACCESSOR_INVALID_IBM",
        "An inverse bind matrix's last row is not 0 0 0 1.",
        threshold="|last row − (0, 0, 0, 1)| > 1e-5",
        limit=EXACT,
    ),
    _r(
        "SK302",
        "ibm-non-finite",
        "error",
        "inverse bind matrix {k} (joint {node}) holds NaN/Inf",
        None,
        "An inverse bind matrix holds NaN or infinity.",
    ),
    _r(
        "SK303",
        "ibm-singular",
        "error",
        "inverse bind matrix {k} (joint {node}) is not invertible (det {det:.3g})",
        None,
        "An inverse bind matrix is singular.",
    ),
    _r(
        "SK304",
        "ibm-shear",
        "warning",
        "inverse bind matrix {k} (joint {node}) basis is not orthogonal "
        "(shear {value:.3g}){more}" + SIZE,
        None,
        "An inverse bind matrix has a sheared basis.",
        threshold="shear > 1e-4 (|cos| between basis columns)",
        limit=FRAME,
        sized=True,
    ),
    _r(
        "SK305",
        "bind-pose-mismatch",
        "info",
        "bind pose differs from rest pose at {n} of {total} joints; largest at joint {node}: "
        "{dt:.4g} units, {angle:.3g} deg ({kind})" + SIZE,
        None,
        "IBM(j)^-1 differs from the rest world(j): the mesh moves when the rig is posed at rest.",
        threshold="bind offset > 1e-4 × skeleton size, or basis difference > 1e-4",
        limit=BIND,
        sized=True,
    ),
    _r(
        "SK306",
        "skin-no-common-root",
        "error",
        "joints of skin {skin} do not have a common root{detail}",
        "SKIN_NO_COMMON_ROOT",
        "The skin's joints are not all in one tree.",
    ),
    _r(
        "SK307",
        "skin-skeleton-invalid",
        "error",
        "skeleton {node} is not a common root of skin {skin}'s joints",
        "SKIN_SKELETON_INVALID",
        "`skin.skeleton` is not an ancestor (or self) of every joint.",
    ),
    _r(
        "SK308",
        "skin-duplicate-joint",
        "error",
        "skin {skin} lists joint {node} twice (also at {first})",
        "DUPLICATE_ELEMENTS",
        "A node is listed twice in `skin.joints`.",
    ),
    _r(
        "SK309",
        "skin-no-scene",
        "error",
        "skinned {node} is in scene {scene}, which holds none of skin {skin}'s joints",
        "NODE_SKIN_NO_SCENE",
        "A skinned mesh node is used in a scene that contains none of its joints.",
    ),
    _r(
        "SK310",
        "ibm-count-too-small",
        "error",
        "inverse bind matrix accessor has {count} elements, skin {skin} has {joints} joints",
        "INVALID_IBM_ACCESSOR_COUNT",
        "Fewer inverse bind matrices than joints.",
    ),
    _r(
        "SK311",
        "ibm-invalid-format",
        "error",
        "inverse bind matrix accessor is {{{type}, {ctype}}}, expected {{MAT4, FLOAT}}",
        "SKIN_IBM_INVALID_FORMAT",
        "The IBM accessor is not MAT4 of FLOAT.",
    ),
    _r(
        "SK312",
        "ibm-bytestride",
        "error",
        "inverse bind matrix bufferView {view} defines byteStride",
        "SKIN_IBM_ACCESSOR_WITH_BYTESTRIDE",
        "The IBM accessor's bufferView has a byteStride.",
    ),
    _r(
        "SK313",
        "joint-empty-name",
        "warning",
        "{n} joint{s} of skin {skin} {have} no name: {nodes}",
        None,
        "A joint without a name (name-based retargeting and animation binding break).",
    ),
    _r(
        "SK314",
        "joint-duplicate-name",
        "warning",
        "joint {node} of skin {skin} has the same name as joint {other}{more}",
        None,
        "Two joints of one skin share a name.",
    ),
    _r(
        "SK315",
        "zero-length-bone",
        "info",
        "joint {node} sits on its parent joint {parent} (zero-length bone){more}",
        None,
        "A joint's rest position coincides with its parent joint's.",
        threshold="distance ≤ 1e-5 × skeleton size",
        limit=EXACT,
    ),
    _r(
        "SK316",
        "skin-too-many-joints",
        "warning",
        "skin {skin} has {count} joints (limit max-joints = {limit})",
        None,
        "A skin has more joints than `max-joints` (default 256; GPU budgets).",
    ),
    # -- skinned mesh nodes
    _r(
        "SK401",
        "skinned-mesh-local-transform",
        "info",
        "skinned {node} has a local transform, which skinning ignores{why}",
        "NODE_SKINNED_MESH_LOCAL_TRANSFORMS",
        "A skinned mesh node has its own transform (the spec says it is ignored). A warning only when the "
        "bind pose differs visibly from the rest pose (an SK305 finding) and skinning the mesh at rest "
        "with the ignored transform applied removes at least half of that mismatch (and a visible "
        "amount, 1e-3 of the extent) against skinning it as the spec says: then the transform is what "
        "placed it, and engines disagree. Info otherwise.",
        threshold="|local − identity| > 1e-5 (matrix entries)",
        limit=EXACT,
    ),
    _r(
        "SK402",
        "skinned-mesh-parent-transform",
        "info",
        "skinned {node} has ancestor {parent} with a transform, which skinning ignores{more}{why}",
        "NODE_SKINNED_MESH_PARENT_TRANSFORMS",
        "A skinned mesh node's ancestors have transforms (ignored; Blender exports the armature object's "
        "transform so). One finding per ancestor, naming its skinned nodes; a warning under the same "
        "condition as SK401 (applying the ignored transforms would remove at least half of the "
        "bind-pose mismatch, and a visible amount), info otherwise.",
        threshold="|local − identity| > 1e-5 (matrix entries)",
        limit=EXACT,
    ),
    _r(
        "SK403",
        "skinned-mesh-non-root",
        "info",
        "skinned {node} is not a root node (parent {parent})",
        "NODE_SKINNED_MESH_NON_ROOT",
        "A skinned mesh node has a parent.",
    ),
    _r(
        "SK404",
        "skin-non-skinned-mesh",
        "error",
        "{node} has skin {skin} but mesh {mesh} has no JOINTS_0/WEIGHTS_0",
        "NODE_SKIN_WITH_NON_SKINNED_MESH",
        "A node with a skin uses a mesh without skinning attributes.",
    ),
    _r(
        "SK405",
        "skinned-mesh-without-skin",
        "warning",
        "{node} uses skinned mesh {mesh} but has no skin",
        "NODE_SKINNED_MESH_WITHOUT_SKIN",
        "A mesh with JOINTS/WEIGHTS is used by a node without a skin.",
    ),
    _r(
        "SK406",
        "animated-skinned-mesh",
        "warning",
        "animation {anim} channel {channel} animates {path} of skinned {node}, which skinning ignores",
        "ANIMATION_CHANNEL_TARGET_NODE_SKIN",
        "An animation drives the TRS of a skinned mesh node (ignored).",
    ),
    # -- vertex skin data
    _r(
        "SK501",
        "joints-index-oob",
        "error",
        "vertex {vertex} uses joint {value}, skin {skin} has {joints} joints{more}",
        "ACCESSOR_JOINTS_INDEX_OOB",
        "A JOINTS_n value is beyond the skin's joint count.",
    ),
    _r(
        "SK502",
        "joints-index-duplicate",
        "error",
        "vertex {vertex} uses joint {value} twice{more}",
        "ACCESSOR_JOINTS_INDEX_DUPLICATE",
        "The same joint appears twice (with weight) in one vertex.",
    ),
    _r(
        "SK503",
        "weights-non-normalized",
        "error",
        "vertex {vertex} weights sum to {value:.8g}{more}",
        "ACCESSOR_WEIGHTS_NON_NORMALIZED",
        "Valid influences of a vertex do not sum to 1.",
        threshold="|sum − 1| > 2e-7 per weight, summed in float32 (the glTF-Validator's test); "
        "normalized integers and Draco-quantised weights: half a quantum each",
        limit=2e-7,
    ),
    _r(
        "SK504",
        "weights-negative",
        "error",
        "vertex {vertex} has negative weight {value:.6g}{more}",
        "ACCESSOR_WEIGHTS_NEGATIVE",
        "A WEIGHTS_n value is negative.",
    ),
    _r(
        "SK505",
        "more-than-four-influences",
        "info",
        "{n} vertices use more than 4 influences ({sets} sets)",
        None,
        "Vertices use JOINTS_1/WEIGHTS_1 (several engines keep only the first 4 influences).",
    ),
    _r(
        "SK506",
        "joints-used-zero-weight",
        "info",
        "{n} use{s} a non-zero joint index with zero weight (first: vertex {vertex}, component "
        "{comp}, joint {value})",
        "ACCESSOR_JOINTS_USED_ZERO_WEIGHT",
        "A JOINTS_n component is non-zero where its weight is 0 (harmless: a zero weight adds nothing; the "
        "validator warns on every such component, skelcli counts them once per primitive).",
    ),
    # -- animations
    _r(
        "SK601",
        "animation-quaternion-non-unit",
        "error",
        "rotation key {key} of {node} has length {length:.6g}{more}",
        "ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION",
        "A rotation output key is not unit length.",
        threshold="|length − 1| > 5e-4 (normalized integers: 2 quanta)",
        limit=UNIT,
    ),
    _r(
        "SK602",
        "animation-input-negative",
        "error",
        "animation {anim} sampler {sampler}: key time {key} is negative ({value:g}){more}",
        "ACCESSOR_ANIMATION_INPUT_NEGATIVE",
        "A sampler input time is negative.",
    ),
    _r(
        "SK603",
        "animation-input-non-increasing",
        "error",
        "animation {anim} sampler {sampler}: key time {key} "
        "({value:g}) is not after the previous ({prev:g}){more}",
        "ACCESSOR_ANIMATION_INPUT_NON_INCREASING",
        "Sampler input times are not strictly increasing.",
    ),
    _r(
        "SK604",
        "animation-target-node-matrix",
        "error",
        "channel animates {path} of {node}, which has a matrix",
        "ANIMATION_CHANNEL_TARGET_NODE_MATRIX",
        "A channel targets TRS of a node that uses `matrix`.",
    ),
    _r(
        "SK605",
        "animation-duplicate-targets",
        "error",
        "channel {channel} has the same target as channel {other} ({path} of {node})",
        "ANIMATION_DUPLICATE_TARGETS",
        "Two channels of one animation drive the same property.",
    ),
    _r(
        "SK606",
        "animation-output-count",
        "error",
        "channel {channel} ({path} of {node}): {interp} sampler with "
        "{keys} keys needs {need} output values, has {count}",
        "ANIMATION_SAMPLER_OUTPUT_ACCESSOR_INVALID_COUNT",
        "The output accessor count does not match the input count and interpolation.",
    ),
    _r(
        "SK607",
        "animation-too-few-keys",
        "error",
        "animation {anim} sampler {sampler}: {interp} needs at least {need} keys, has {keys}",
        "ANIMATION_SAMPLER_INPUT_ACCESSOR_TOO_FEW_ELEMENTS",
        "Too few keyframes for the interpolation.",
    ),
    _r(
        "SK608",
        "rotation-hemisphere-flip",
        "info",
        "rotation keys {key} and {next} of {node} are in opposite "
        "hemispheres (dot {dot:.3g}) in {anim}{more}",
        None,
        "LINEAR rotation keys with a negative dot product: the spec's slerp takes the shortest arc, so conforming "
        "engines do not spin; engines that nlerp without the sign check do (STEP keys never interpolate).",
        threshold="dot < −1e-4",
        limit=FRAME,
    ),
    _r(
        "SK609",
        "animation-pointer-ignored",
        "info",
        "animation {anim}: {n} KHR_animation_pointer channel{s} target{v} something other than node "
        "transforms (ignored)",
        None,
        "KHR_animation_pointer channels that animate materials, cameras, lights...: nothing a skeleton has, "
        "so skelcli ignores them (node translation/rotation/scale pointers are node channels).",
    ),
    _r(
        "SK610",
        "cubic-rotation-hemisphere-flip",
        "warning",
        "CUBICSPLINE rotation keys {key} and {next} of {node} "
        "are in opposite hemispheres (dot {dot:.3g}) in {anim}{more}",
        None,
        "CUBICSPLINE rotation keys with a negative dot product: the Hermite curve passes near the zero quaternion "
        "and the normalised rotation sweeps a large arc between the keys, in every conforming engine.",
        threshold="dot < −1e-4",
        limit=FRAME,
    ),
    _r(
        "SK611",
        "animation-sampler-bytestride",
        "error",
        "animation {anim} sampler {sampler} {which} accessor {acc}: bufferView {view} defines "
        "byteStride {stride}{more}",
        "ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE",
        "An animation sampler's input or output accessor lies in a bufferView with a byteStride (the spec "
        "forbids it; one finding per bufferView, with the count of other sampler accessors in it).",
    ),
    # -- humanoid (VRM 1.0 humanoid.md / tpose.md; run on files with a VRMC_vrm, VRM or VRMC_vrm_animation
    #    map, and on any rig with `check --humanoid` or `--map`)
    _r(
        "SK701",
        "humanoid-unknown-bone",
        "error",
        "{bone!r} is not a VRM {version} humanoid bone{hint}",
        None,
        "The humanoid map names a bone the VRM version does not have (three-vrm ignores it).",
    ),
    _r(
        "SK702",
        "humanoid-bad-node",
        "error",
        "bone {bone}: node {node} is not a node index (0..{last})",
        None,
        "A humanoid bone's `node` is missing, not an integer or out of range.",
    ),
    _r(
        "SK703",
        "humanoid-duplicate-bone",
        "error",
        "bone {bone} is listed again (first at {first}; the first wins)",
        None,
        "VRM 0.x: the same humanoid bone appears twice in `humanBones`.",
    ),
    _r(
        "SK704",
        "humanoid-shared-node",
        "error",
        "bone {bone} is on node {node}, which is already bone {other}",
        None,
        "Two humanoid bones on one node: each bone needs its own node.",
    ),
    _r(
        "SK705",
        "humanoid-bad-type",
        "error",
        "expected {expected}, got {found}",
        None,
        "A humanoid map value has the wrong JSON type (or the map is missing from its extension).",
    ),
    _r(
        "SK706",
        "humanoid-missing-required",
        "error",
        "required humanoid {bones} not mapped{why}",
        None,
        "A bone the VRM spec requires (hips, spine, head, upper/lower legs, feet, upper/lower arms, hands) is "
        "absent. For an automatic map (a rig that is not an avatar) this is one info naming every missing bone.",
    ),
    _r(
        "SK707",
        "humanoid-not-descendant",
        "error",
        "bone {bone} (node {node}) is not below its parent bone {parent} (node {parent_node})",
        None,
        "A humanoid bone's node is not a descendant of its parent bone's node as humanoid.md's parent table "
        "says (non-humanoid nodes in between are allowed; a missing optional parent is skipped).",
    ),
    _r(
        "SK708",
        "humanoid-missing-parent",
        "error",
        "bone {bone} needs its parent bone {parent}, which is not mapped",
        None,
        'A bone humanoid.md marks "needs parent" (upperChest, finger intermediates and distals, thumb proximal) '
        "without its parent bone.",
    ),
    _r(
        "SK709",
        "humanoid-non-positive-scale",
        "error",
        "bone {bone} ({node}) has scale {scale}",
        None,
        "A humanoid bone's node has a zero or negative scale component (humanoid.md forbids them).",
    ),
    _r(
        "SK710",
        "humanoid-extension-undeclared",
        "warning",
        "{extension} is used but not listed in extensionsUsed",
        None,
        "The humanoid extension is present but `extensionsUsed` does not name it.",
    ),
    _r(
        "SK711",
        "humanoid-map-ignored",
        "info",
        "{ignored} humanoid map is ignored: {used} wins (as three-vrm reads it)",
        None,
        "The file carries two humanoid maps; the VRMC_vrm one is used, then VRM, then VRMC_vrm_animation.",
    ),
    _r(
        "SK720",
        "humanoid-not-facing-forward",
        "warning",
        "the avatar faces {angle:.3g}° away from {axis}" + TILT,
        None,
        "tpose.md: a VRM 1.0 avatar faces +Z (VRM 0.x: −Z); the facing is (hips→head) × (left→right thigh).",
        threshold="angle > 10°",
        limit=10.0,
        sized=True,
    ),
    _r(
        "SK721",
        "humanoid-not-grounded",
        "warning",
        "the lowest foot joint ({bone}) is at Y = {y:.3g} ({frac:.2g} of the body height){more}",
        None,
        "tpose.md: the avatar stands on Y = 0; the lowest foot/toe joint (above the sole) is judged at 10 % of the "
        "body height (hips→head chain plus the mean leg length).",
        threshold="|Y| > 0.1 × body height",
        limit=0.1,
        sized=True,
    ),
    _r(
        "SK722",
        "humanoid-leg-not-upright",
        "warning",
        "bone {bone} points {angle:.3g}° away from straight down" + TILT,
        None,
        "tpose.md: legs straight down (upper and lower leg measured from their bone to the next).",
        threshold="angle > 10°",
        limit=10.0,
        sized=True,
    ),
    _r(
        "SK723",
        "humanoid-torso-not-upright",
        "warning",
        "bone {bone} points {angle:.3g}° away from straight up" + TILT,
        None,
        "tpose.md: hips, spine, chest, neck and head stacked upright.",
        threshold="angle > 10°",
        limit=10.0,
        sized=True,
    ),
    _r(
        "SK724",
        "humanoid-arm-not-horizontal",
        "warning",
        "bone {bone} points {angle:.3g}° away from the horizontal ±X axis (T-pose)" + TILT,
        None,
        "tpose.md: arms straight out along ±X (upper and lower arm); an A-pose is 30–45° off.",
        threshold="angle > 5°",
        limit=5.0,
        sized=True,
    ),
    _r(
        "SK725",
        "humanoid-palm-not-down",
        "warning",
        "the {bone} palm faces {angle:.3g}° away from −Y" + TILT,
        None,
        "tpose.md: palms face down (normal from the hand and the index and little finger bases).",
        threshold="angle > 10°",
        limit=10.0,
        sized=True,
    ),
    _r(
        "SK730",
        "humanoid-asymmetric-limb",
        "warning",
        "the limb from {bone} reaches {ratio:.4g}× as far from {root} (to {end}) as its twin {twin}"
        + ASYM,
        None,
        "Left/right symmetry of the rest pose: the distance from the trunk bone a limb hangs from to the limb's "
        "last bone mapped on both sides (foot, hand, else the lower leg or arm) differs from its twin's.",
        threshold="|reach ratio − 1| > 5 %",
        limit=0.05,
        sized=True,
    ),
    _r(
        "SK731",
        "humanoid-mirrored-side",
        "warning",
        "left bone {bone} lies {disp:.3g} units on the body's right of its twin ({frac:.2g} of the body height)",
        None,
        "A left bone on the right side of the body (the body's left from where the toes point, else the facing "
        "the VRM version prescribes): the limbs are mirrored wrongly.",
        threshold="offset > 1e-5 × body height",
        limit=1e-5,
        sized=True,
    ),
    *(_m(*row) for row in _MOTION),
)


BY_CODE: dict[str, Rule] = {r.code: r for r in RULES}
BY_NAME: dict[str, Rule] = {r.name: r for r in RULES}


def resolve_selectors(items, what: str) -> set[str]:
    """Codes matched by selectors (code prefixes like 'SK1', full codes, rule names or 'ALL')."""
    out: set[str] = set()
    for item in items:
        s = str(item).strip()
        if not s:
            continue
        if s.upper() == "ALL":
            out.update(BY_CODE)
            continue
        if s in BY_NAME:
            out.add(BY_NAME[s].code)
            continue
        hits = {c for c in BY_CODE if c.startswith(s.upper())}
        if not hits:
            raise ValueError(f"{what}: unknown rule code or prefix {s!r}")
        out |= hits
    return out


# A file that cannot be read or checked is always reported: --select never drops these, and
# only an ignore naming the exact code does (a prefix like SK0 or ALL does not).
UNREADABLE = frozenset({"SK000", "SK001", "SK002"})


def resolve_ignores(items, what: str) -> set[str]:
    """Codes an ignore list switches off: its selectors, the unreadable codes only by exact code."""
    exact = {str(i).strip().upper() for i in items}
    return {c for c in resolve_selectors(items, what) if c not in UNREADABLE or c in exact}


def severity_text(r: Rule) -> str:
    """The severity column: sized rules are info below the visible displacement."""
    mant, exp = f"{VISIBLE:.0e}".split("e")
    return (
        f"{r.severity} (info below {mant}e{int(exp)} × extent)"
        if r.sized and r.severity != "info"
        else r.severity
    )


def markdown_table() -> str:
    """The README rule table."""
    lines = [
        "| Code | Name | Severity | Threshold | glTF-Validator | Fix | Description |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in RULES:
        v = f"`{r.gltf_validator}`" if r.gltf_validator else "–"
        fix = ("`" + r.fix.replace("|", "\\|") + "`") if r.fix else "–"
        desc = r.description.replace("|", "\\|")
        th = r.threshold.replace("|", "\\|") if r.threshold else "–"
        lines.append(
            f"| {r.code} | `{r.name}` | {severity_text(r)} | {th} | {v} | {fix} | {desc} |"
        )
    return "\n".join(lines) + "\n"


def text_table() -> str:
    w = max(len(r.name) for r in RULES)
    wv = max(len(r.gltf_validator or "-") for r in RULES)
    return "".join(
        f"{r.code}  {r.name:<{w}}  {r.severity:<7}  {'fix' if r.fixable else '-  '}  "
        f"{r.gltf_validator or '-':<{wv}}  {r.threshold}".rstrip()
        + "\n"
        for r in RULES
    )
