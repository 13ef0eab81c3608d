"""The live page's words: what it shows and what the outcomes mean."""

INTRO = """### paperviz · live
A simulated robot hand bends a paper sheet from **D** to **A** without creasing it. A 500 fps
camera watches four printed dots; when it sees the edge go straight, the hand switches action.
Pick a set-up below and start it with the green button; slow it down to watch the switch."""

LEGEND = """**Shapes** are named after the more curved edge and the way it bulges (α runs along x, β along y):

- **D**: β bulges up, the sheet sagging from the grip: every trial starts here. (The sheet is
  laid flat and sags into D while the hand takes it, the set-up before the shapes are counted;
  held at both sides, A5 sags too little to count as curved and starts flat, in C.)
- **E**: β bulges down.
- **C**: flat, neither edge curved: every good transition passes through it.
- **B**: α bulges down.
- **A**: α bulges up: the goal, the sheet held taut along β.

**The trigger** waits for the camera to see the tracked edge go straight: each dot is searched
for only in a small window around where it was, a cubic spline is fitted through the four, and
when its bend falls inside the straight band (or crosses zero) the hand switches, a few ms early
to make up for its motors' lag. *Predictive* does the same, and when a dot is hidden (a finger,
or the sheet turned edge-on) it takes where the dot should be from a model of the sheet run
along the hand's moves, fitted to the dots still seen, so the switch still comes on time.
*Open loop* switches at fixed times instead; *oracle* feeds the same trigger the simulator's
true curvature.

**Events** tell each switch of the hand by the seed's name (*t* for one hand, *t1* and *t2*
for two) and what ended it: the camera, the camera with a hidden dot predicted, the oracle, a
fixed time (open loop), or nothing (a timeout: the hand stopped waiting).
**The camera** knows only how the edges it tracks look in its picture (one hand: β alone), so
the status line gives that ("camera: β looks bent down"), not a shape: in the one-handed hold
the sheet is in A, and α's arch makes β look bent down in perspective though it is nearly
straight. The trigger needs no more: the moment β looks straight.

**Outcomes**
- *success*: the sheet ends in A and stays there, no crease, no slip.
- *crease*: a fold gathered on one grid line (a stage was skipped, the switch came late, or
  the hand arched the edge while the sheet still drooped): creased paper never bends evenly again.
- *slip*: a pad let go, pulled harder than friction holds (the sheet was overstretched).
- *early* / *late*: a switch came before or after the moment its edge went straight, and
  the sheet creased or did not end in A: the timing was wrong (fixed timing's failure).
- *wrong-final-shape*: the sheet did not end in A for another reason (a slow swing: gravity won).
- *marker-lost*: the camera lost sight of a dot while the hand waited for it, so the switch came
  too late (vision's failure, as in the seed paper).

**Colours**: the sheet red where it bulges toward its top side, blue where it caves in, white
where flat; dots green when found, red when lost, magenta where the predictive trigger puts a hidden one; the blue line is the fitted spline; an amber
frame round the camera image marks the frame the trigger fired on."""

AT_CAP = ("All {cap} simulations are running (one per core, so each keeps its speed). "
          "Watch one of them below, or try again when one ends.")
