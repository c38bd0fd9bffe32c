"""The paper's Domain IV: a cup handed from a Sawyer to a mobile base and on to a second Sawyer.

No code, scene or data was ever published for this domain: only the paper's prose (Sec. IV-D,
Fig. 5 right, appendix B) and its outcome (Omega Optimization >= 30 % success, every other
condition < 2 %, CO never succeeded in 1030 trials). Everything below was designed for
ipd_drake from that prose; the design study that measured the scene is summarised here.

**What the paper fixes.** Two Sawyer arms at two tables and a 2-DOF holonomic mobile base
(x, y; no rotation). The cup goes from arm 1 to the base and from the base to arm 2. Three
constraints: (1) the cup upright throughout, (2) a positional constraint on arm 1 and the base
for the transfer to the base, (3) a positional constraint on the base near arm 2 for the
transfer to arm 2. A T-shaped wall and the transfer positions induce intersection point
dependence (IPD). Omega Optimization is Domain III's for each manipulator; KDE bandwidth 0.15,
CBiRRT2, 90 % biased / 10 % uniform sampling.

**Design decisions** (files: :mod:`.scene`, :mod:`.constraints`, :mod:`.problem`,
:mod:`.synthetic`, :mod:`.experiment`, :mod:`.replay`, :mod:`.cli`):

1. *Models.* ``models/robots/mobile_base/mobile_base.urdf`` (prismatic ``base_x`` in
   [-1.25, 1.25] m and ``base_y`` in [-0.60, 0.70] m, a full-height 0.40 m chassis so that the
   tables and pedestals are plain 2-D obstacles for it, a tray with a narrow raised cup stand,
   frame ``cup_spot`` on the stand's top at 0.75 m: a side-grasped cup needs the wrist to hang
   beside the stand, which a flat tray or a ring would block), ``models/objects/t_wall.sdf``
   (0.80 m high: it blocks the base for certain but not arm 1, which must reach over the stem
   to serve both sides of it), two ``handover_table.sdf``, and ``models/scenes/handover.dmd.yaml``
   with ``sawyer_1`` (facing +y at (-0.15, -1.10)), ``mobile_base`` and ``sawyer_2`` (facing -y
   at (0.80, 1.20)) welded at their pedestals; its header has a sketch.
2. *The trap.* The T's stem runs from the crossbar down to arm 1's pedestal feet, and the
   crossbar runs past the base's x limit: stem, crossbar and joint limits close a **pocket**.
   The base's free space (cup on the tray, arms waiting) has two connected components, 1.65 m^2
   with the start and 0.47 m^2 in the pocket. Transfer region A (the base's x in
   [-0.80, 0.25], y in [-0.60, -0.45]) straddles the stem: 27.6 % of its free area is on the
   start side, 72.4 % in the pocket, and arm 1 can set the cup down from every free cell of it
   (168 of 168 on a 2.5 cm grid): the pocket side satisfies constraint 2 as well as the start
   side does, it just leads nowhere. Region B (x in [0.55, 1.05], y in [0.40, 0.70], under arm
   2) lies wholly in the start's component. So the choice of the intersection point entering
   transfer A decides the rest: from the pocket neither the start nor region B is reachable.
   Transfer A also has a second point (leaving it), which must be on the same side (the base
   cannot cross the stem inside region A). A B-side trap (a part of region B from which arm 2
   cannot reach the tray) was not built: the nearest-point program of CO never returns a
   point there that fails later, so it would not discriminate.
3. *Configuration.* q is the plant's 16 positions: arm 1 (0-6), base x, y (7, 8), arm 2
   (9-15), rad and m; our demonstration files name the groups (``coordinate_groups``).
4. *Constraints* (:mod:`.constraints`): 1 the tilt cone (0.12 rad, as pouring) on the holding
   hand's cup axis (no rows while the tray holds the cup: it is level by construction);
   2 arm 1's grasp point relative to the tray's cup spot in a box (x, y +-0.02 m, z 0.066-0.078
   m: the cup's bottom 6-18 mm above the stand; 6 mm because a 0.12 rad tilt lowers the rim by
   4.8 mm) plus the base in region A; 3 the base in region B, arm 2's grasp point in the same
   box, and arm 2's hand upright (else the grasp would not be aligned with the standing cup).
   All are manifolds-layer residuals (relative :class:`~ipd_drake.manifolds.pose.
   FrameConstraint` s), so the Omega program expresses them with Drake's C++ constraints.
5. *Sequence, holders, moving robots* (:mod:`.problem`): demonstrated
   ``(1) -> (1,2) -> (1) -> (1,3) -> (1)``; arm 1 holds the cup until a set with 2 is left, the
   tray until a set with 3 is left, then arm 2. Arm 1 and the base move while arm 1 holds it;
   all three while the tray carries it without 3 (arm 1 must retract from the cup, arm 2 come
   down to it); the base and arm 2 in (1,3); arm 2 alone at the end. The planner samples,
   steers and projects only the moving coordinates.
6. *Scenes.* One scene variant per holder (the cup welded to arm 1's hand, the tray's cup spot
   or arm 2's hand), each with its own collision checker (robot: the three robots and the cup)
   and Omega program; the two hand-over points use a variant holding both copies of the cup
   (filtered against each other), so one program and one check make them valid for both
   holders.
7. *Omega Optimization* (:class:`~ipd_drake.omega.robot.RobotOmegaOptimizer`): one program per
   transition over the coordinates that move in the segment it ends, with the residuals of both
   sets, the minimum-distance constraint (5 mm: the Sawyer's conservative capsules keep some
   link pairs 5-20 mm apart in natural postures) and the joint-space keyframe term; NLopt.
8. *Planner.* CBiRRT2 with the Sawyer's settings (0.35 step, trees connected within 0.05, 30 s
   and 5000 iterations per segment), 10 % uniform samples when biased, KDE bandwidth 0.15 (rad
   and m), 30 shortcuts and projected densification to 0.05 per segment. The metric weights the
   base's metres by 10: with plain L2 the arms' joint ranges dominate the nearest-neighbour
   search and the 16-coordinate segment with uniform sampling needed 10x the iterations.
9. *Demonstrations* (:mod:`.synthetic`): none were published, so a synthetic teleoperator
   drives one robot at a time along the design study's route, with human-like noise and early
   or late annotation toggles; three demonstrations by default. It uses the start side of
   region A (a demonstrator who knows the wall); a misleading share of its demonstrations
   (``--synthetic-misleading``, ``study misleading``) sets the cup down in the pocket instead,
   driving through the stem (a demonstration no real base could give: the one choice that dooms
   the rest, as issue 12 asks).
10. *Metrics* (:mod:`.experiment`): success = every point and segment found; A2S over the
    cup's world position trace; A2F at the strict tolerance (1e-3) every 0.01; the hand-over
    columns (points on the sets, cup jump at a change of holder, side of the stem at transfer
    A) explain CO's and KF's outcomes.

**Known limits.** The holders' grasps are fixed, so the cup jumps when its holder changes: a
cup released anywhere in the transfer box is put on the stand's fixed pose (up to 3.1 cm at
the box's corner), and arm 2 takes it at its own fixed grasp. There is no floor in the scene
(only welded bodies are near it, so nothing collides with it). A KF point is the raw keyframe
sample: the plan through it is found (our CBiRRT2 accepts off-manifold roots) but the cup is set
down centimetres above the stand; that is why KF plans "succeed" far more often than the paper's
< 2 % while their hand-overs are not on the sets.
"""
