# Cycloidal-propeller geometries, kinematics and section data for
# cyclo_ocp.propeller.reference (load_rotor).  DATA, not code.
#
# Every entry is {value: ..., source: "..."}.  Unit suffixes are converted on
# load: *_in -> m (x 0.0254), *_deg -> rad; everything else is SI.
# "seed" = shared/seed/000_2a4cca345178ccfb.txt (Texas A&M UUV + CP paper);
# "ref README" = shared/reference/README.md (Benedict 2010 measurements).
#
# Entries under `defaults` apply to every rotor unless the rotor overrides them.

defaults:
  pivot_fraction:   {value: 0.25, source: "assumed: quarter-chord pivot; Benedict (2010) best pivot 25-35 % chord (ref README)"}
  lift_slope:       {value: null, source: "null -> seed Eq. 12, 2 pi/(1 + 2 pi/(2 AR)) with AR = span/chord"}
  cd0:              {value: 0.014, source: "NACA 0009/0010 zero-lift drag near Re = 1e5 (typical low-Re section data, e.g. Selig/Sheldahl-Klimas range 0.010-0.020)"}
  re_ref:           {value: 1.0e+5, source: "reference Reynolds number of cd0"}
  re_exponent:      {value: 0.3, source: "assumed: Cd0 ~ Re^-0.3, between laminar (-0.5) and turbulent (-0.2) skin-friction laws"}
  cd2:              {value: 1.0, source: "assumed: attached-flow drag growth Cd = Cd0 + cd2 sin^2(alpha); thin sections at Re 3e4-3e5 reach ~0.03-0.05 at 8-10 deg"}
  alpha_stall_deg:  {value: 25.0, source: "assumed dynamic-stall angle (static ~10 deg delayed by pitching at k ~ 0.15-0.2); Benedict (2010) saw no stall up to 45 deg pitch amplitude"}
  stall_width_deg:  {value: 3.0, source: "assumed smooth stall transition width"}
  cd_max:           {value: 1.5, source: "flat-plate normal-force coefficient of a finite blade without end plates (2-D value 1.98; AR 3-6 about 1.2-1.6)"}
  span_efficiency:  {value: 0.9, source: "assumed span efficiency of each blade's trailing vortices: induced drag Cl^2/(pi e AR), consistent with the reduced lift slope of seed Eq. 12"}
  suction_re_low:   {value: 5.0e+4, source: "leading-edge suction lost below the laminar-separation critical Re of thin sections, ~5e4-1e5 (Lissaman 1983); lost suction -> Polhamus vortex normal force (seed 2.1, Halder & Benedict 2018)"}
  suction_re_high:  {value: 1.5e+5, source: "full leading-edge suction above this Re (Lissaman 1983 range); smoothstep in log Re between"}
  unsteady:         {value: true, source: "Theodorsen C(k) lag on the 3/4-chord normal wash (seed 2.1; Halder & Benedict 2018)"}
  added_mass:       {value: true, source: "non-circulatory (apparent-mass) normal force rho pi c^2/4 dW/dt (Theodorsen 1935)"}
  k_profile:        {value: 1.0, source: "calibration factor on profile drag; 1 = physics only"}
  k_induced:        {value: 1.0, source: "calibration factor on induced velocity; 1 = physics only"}
  momentum_smoothing: {value: 0.5, source: "smooth mass-flow speed U of the momentum balance (reference.mass_flow_speed): exact in hover, Glauert |V0+v| in working/windmill states; delta = 0 is the old hard max(|V0+v|, |v|); 0.5 keeps dh/dk >= 0.26 U (unique, Lipschitz inflow) and raises v/vh in the vortex-ring state by <= 9 % (helicopter data: more, see docs)"}
  recirculation_chi: {value: 0.9, source: "through-flow ratio chi = |V+v|/(|V|+|v|) below which the DMST blends (smoothstep) to Glauert's uniform single-disc inflow: the recirculating vortex-ring / turbulent-wake states have no through-flow direction for the DMST layout; 0.9 chosen for smooth, converged descent-cone loads (0.5 left steep flanks, 0.7 a held-out worst surrogate error of 5.2 %), hover/climb/cruise (chi = 1) untouched"}
  n_azimuth:        {value: 48, source: "numerics: azimuth stations (multiple of 4; 24 streamtubes)"}
  max_iter:         {value: 120, source: "numerics: fixed-point iterations of the streamtube balance"}
  tol:              {value: 1.0e-6, source: "numerics: induced-velocity change / (|omega| R + |V|) for convergence"}
  relax:            {value: 0.5, source: "numerics: under-relaxation of the fixed point"}

water: &water
  rho:  {value: 1025.0, source: "sea water (seed 3.1: the model only changes density to water)"}
  nu:   {value: 1.05e-6, source: "sea water at about 20 C"}

air: &air
  rho:  {value: 1.225, source: "seed Table 1 air density"}
  nu:   {value: 1.5e-5, source: "air at about 15-20 C"}

rotors:
  uuv:
    description: "Model CP fitted to the Explorer UUV (seed Table 5, section 4.2)"
    <<: *water
    n_blades:            {value: 4, source: "seed Table 5"}
    chord_in:            {value: 2.0, source: "seed Table 5"}
    radius_in:           {value: 7.0, source: "seed Table 5"}
    span_in:             {value: 7.0, source: "seed Table 5"}
    section:             {value: "NACA 0009", source: "seed Table 5"}
    kinematics:          {value: cycloidal, source: "seed 4.2: cycloidal pitching, seed Eq. 2"}
    eccentricity:        {value: 0.48, source: "seed 4.2"}
    pitch_amplitude_deg: {value: [45.0, 35.0], source: "seed 4.2: 45 deg first half, 35 deg second half revolution; Eq. 2 scaled by a = amplitude/asin(e) (Eq. 2 alone peaks at 28.7 deg)"}
    design_phase_deg:    {value: 96.0, source: "seed 4.2 design phase (paper convention; compare with pure-thrust phase of this model)"}
    calibration:
      # ONE calibration factor.  Fitted (curves.fit_profile_factor: least squares on
      # log(P_model/P_paper)) only to the seed's two published shaft powers of Table 7
      # (165 rpm 110 W, 150 rpm 87 W at 0.1 m/s); fit result 0.365 -> 0.37.  Held out:
      # Table 8 (243 rpm 329 W, 183 rpm 134 W in 0.5 m/s heave; +2 % / +8 %), Table 6
      # (196 rpm, 1.5 m/s, 80 W: the model's thrust exceeds the paper's there and no drag
      # factor fixes it) and Benedict's air rotors (not calibrated).  Before the
      # lumped-vortex blade force (energy-consistent; docs/propeller_reference.md) the
      # factor, then fitted on Tables 7 and 8 together, was 0.65: the paper's model powers
      # appear to carry the spurious shaft-power credit the old formulation had.
      k_profile: {value: 0.37, source: "fitted to seed Table 7 powers (curves.fit_profile_factor -> 0.365), Table 8 held out, see docs/propeller_reference.md"}
      k_induced: {value: 1.0, source: "not calibrated (kept at the momentum-theory value)"}

  tamu_baseline:
    description: "TAMU baseline CP (seed Table 4); kinematics not published there, Table 5's are used"
    <<: *water
    n_blades:            {value: 4, source: "seed Table 4"}
    chord_in:            {value: 2.0, source: "seed Table 4"}
    radius_in:           {value: 3.0, source: "seed Table 4"}
    span_in:             {value: 5.0, source: "seed Table 4"}
    section:             {value: "NACA 0009", source: "seed Table 4"}
    kinematics:          {value: cycloidal, source: "assumed: same as seed 4.2 (Table 4 lists geometry only)"}
    eccentricity:        {value: 0.48, source: "assumed: seed 4.2"}
    pitch_amplitude_deg: {value: [45.0, 35.0], source: "assumed: seed 4.2"}

  wind_tunnel_rig:
    description: "Wind-tunnel validation rig of Halder & Benedict (2018), seed Table 1"
    <<: *air
    n_blades:            {value: 4, source: "seed Table 1"}
    chord_in:            {value: 0.665, source: "seed Table 1"}
    radius_in:           {value: 3.0, source: "seed Table 1"}
    span_in:             {value: 6.25, source: "seed Table 1"}
    section:             {value: "NACA 0010", source: "assumed (not in Table 1): the Benedict-group MAV section"}
    kinematics:          {value: sinusoidal, source: "seed 3.1: blades pitched sinusoidally, Eq. 1"}
    pitch_amplitude_deg: {value: [45.0, 45.0], source: "seed Table 1"}
    design_phase_deg:    {value: 90.0, source: "seed Table 1 phase"}

  benedict_4blade:
    description: "Benedict (2010) hover rotor, 4 blades (ref README)"
    <<: *air
    n_blades:            {value: 4, source: "ref README, Benedict 2010"}
    chord_in:            {value: 1.3, source: "ref README, Benedict 2010"}
    radius_in:           {value: 3.0, source: "ref README, Benedict 2010"}
    span_in:             {value: 6.25, source: "ref README, Benedict 2010"}
    section:             {value: "NACA 0010", source: "ref README, Benedict 2010"}
    kinematics:          {value: sinusoidal, source: "ref README: symmetric pitching"}
    pitch_amplitude_deg: {value: [40.0, 40.0], source: "ref README: symmetric 40 deg"}

  benedict_3blade:
    description: "Benedict (2010) hover rotor, 3 blades (ref README)"
    <<: *air
    n_blades:            {value: 3, source: "ref README, Benedict 2010"}
    chord_in:            {value: 1.0, source: "ref README, Benedict 2010"}
    radius_in:           {value: 3.0, source: "ref README, Benedict 2010"}
    span_in:             {value: 6.0, source: "ref README, Benedict 2010"}
    section:             {value: "NACA 0010", source: "ref README, Benedict 2010"}
    kinematics:          {value: sinusoidal, source: "ref README: symmetric pitching"}
    pitch_amplitude_deg: {value: [40.0, 40.0], source: "ref README: symmetric 40 deg"}
