<?xml version="1.0" encoding="UTF-8"?>
<!--
  RescueBoat: the interface of RescueBoat.fmu and its one source of truth.
  The variable table in fmu/src/variables.rs is tested against this file (fmu/tests/model_description.rs):
  any difference fails the build's tests. Change the guid whenever the interface changes.
  Frame: local NED, x north, y east, heading psi from north towards east.
-->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="RescueBoat"
  guid="{b8f0a4a8-afac-448e-aeea-3e02de77c300}"
  description="Water-rescue boat after Qi &amp; Ke: artificial-fluid path planning, 3-DOF vessel dynamics, QP thrust allocation and constant-thrust fitting, in the local NED frame (x north, y east, psi from north)"
  author="rescue-boat project"
  version="0.1.0"
  copyright="rescue-boat project"
  license="MIT OR Apache-2.0"
  generationTool="rescue-fmu package-fmu"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="RescueBoat"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.s"><BaseUnit kg="1" m="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Arrival, retargeting, loading the scenario, (re)building the simulation (follows loggingOn)"/>
    <Category name="logStatusWarning" description="Warnings: the boat inside an obstacle, no usable resource location (on unless switched off)"/>
    <Category name="logStatusDiscard" description="Steps that could not be completed (fmi2Discard) and why (on unless switched off)"/>
    <Category name="logStatusError" description="Errors: bad arguments, illegal call sequences, bad scenario or vessel files (on unless switched off)"/>
    <Category name="logStatusFatal" description="Fatal errors: an internal failure caught at the C boundary (on unless switched off)"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="120" stepSize="0.05"/>

  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="scenario" valueReference="1" causality="parameter" variability="fixed" initial="exact"
      description="Scenario: a path to a scenario TOML file, or the TOML text itself (text if it contains a newline or '='); empty = resources/scenarios/paper-table2.toml">
      <String start=""/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="vessel" valueReference="2" causality="parameter" variability="fixed" initial="exact"
      description="Vessel: a path to a vessel TOML file, or the TOML text itself; empty = the scenario's vessel, else resources/vessels/otter.toml">
      <String start=""/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="control_mode" valueReference="3" causality="parameter" variability="fixed" initial="exact"
      description="0 = the boat's dynamics run inside the FMU; 1 = controller only: the FMU reads the measured state (x_meas ... r_meas) and outputs thrusts">
      <Integer start="0" min="0" max="1"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="mode" valueReference="4" causality="parameter" variability="fixed" initial="exact"
      description="Planner space: &quot;surface&quot; (the boat stays at z = 0) or &quot;3d&quot;; default (or empty): the scenario's">
      <String start="surface"/></ScalarVariable>
    <!-- index 5 --><ScalarVariable name="rho0" valueReference="5" causality="parameter" variability="fixed" initial="exact"
      description="Repulsion coefficient rho0 of the flow field (eq 41); default: the scenario's">
      <Real start="1" min="0"/></ScalarVariable>
    <!-- index 6 --><ScalarVariable name="sigma0" valueReference="6" causality="parameter" variability="fixed" initial="exact"
      description="Tangential coefficient sigma0 of the flow field (eq 41); default: the scenario's">
      <Real start="1" min="0"/></ScalarVariable>
    <!-- index 7 --><ScalarVariable name="d0" valueReference="7" causality="parameter" variability="fixed" initial="exact"
      description="Minimum permitted distance D0 to an obstacle surface; default: the scenario's">
      <Real start="0.5" unit="m" min="0"/></ScalarVariable>
    <!-- index 8 --><ScalarVariable name="lambda0" valueReference="8" causality="parameter" variability="fixed" initial="exact"
      description="Saturation threshold lambda0 of the perturbation (eq 42); default: the scenario's">
      <Real start="0.1" min="0"/></ScalarVariable>
    <!-- index 9 --><ScalarVariable name="speed" valueReference="9" causality="parameter" variability="fixed" initial="exact"
      description="Planned speed C of the flow field; default: the scenario's">
      <Real start="1" unit="m/s" min="0"/></ScalarVariable>
    <!-- index 10 --><ScalarVariable name="levels" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="Constant-thrust fitting: number of thrust levels N per direction (levels L*Fhat/N, L in -N..N)">
      <Integer start="10" min="1"/></ScalarVariable>
    <!-- index 11 --><ScalarVariable name="slot" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="Constant-thrust fitting: slot length Delta T, the shortest time a thrust level is held">
      <Real start="0.2" unit="s" min="0"/></ScalarVariable>
    <!-- index 12 --><ScalarVariable name="gamma" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Constant-thrust fitting: impulse error bound gamma per thrust arc; 0 = Fhat*DeltaT/(2N) for each thruster, the smallest bound that can always be met">
      <Real start="0" unit="N.s" min="0"/></ScalarVariable>
    <!-- index 13 --><ScalarVariable name="x0" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Initial north position; default: the scenario's start">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 14 --><ScalarVariable name="y0" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Initial east position; default: the scenario's start">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 15 --><ScalarVariable name="psi0" valueReference="15" causality="parameter" variability="fixed" initial="exact"
      description="Initial heading from north towards east; default: along the planned flow at the scenario's start (the start value is that heading on the default scenario)">
      <Real start="0.6284714707842621" unit="rad" displayUnit="deg"/></ScalarVariable>
    <!-- index 16 --><ScalarVariable name="dt" valueReference="16" causality="parameter" variability="fixed" initial="exact"
      description="Internal control and integration step; the fitting slot must be a whole multiple of it. A communication step of any length is done in steps of dt (the last one partial when h is not a multiple)">
      <Real start="0.02" unit="s" min="0"/></ScalarVariable>

    <!-- index 17 --><ScalarVariable name="goal_x" valueReference="50" causality="input" variability="continuous"
      description="Goal, north; a change of 1 mm or more retargets at the next step (default: the scenario's goal). At the start the boat holds station (arrived); inside an obstacle it holds until the goal is moved out">
      <Real start="40" unit="m"/></ScalarVariable>
    <!-- index 18 --><ScalarVariable name="goal_y" valueReference="51" causality="input" variability="continuous"
      description="Goal, east; a change of 1 mm or more retargets at the next step (default: the scenario's goal). At the start the boat holds station (arrived); inside an obstacle it holds until the goal is moved out">
      <Real start="40" unit="m"/></ScalarVariable>
    <!-- index 19 --><ScalarVariable name="current_x" valueReference="52" causality="input" variability="continuous"
      description="Water current, north component">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 20 --><ScalarVariable name="current_y" valueReference="53" causality="input" variability="continuous"
      description="Water current, east component">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 21 --><ScalarVariable name="disturbance_X" valueReference="54" causality="input" variability="continuous"
      description="External surge force on the boat, body frame">
      <Real start="0" unit="N"/></ScalarVariable>
    <!-- index 22 --><ScalarVariable name="disturbance_Y" valueReference="55" causality="input" variability="continuous"
      description="External sway force on the boat, body frame">
      <Real start="0" unit="N"/></ScalarVariable>
    <!-- index 23 --><ScalarVariable name="disturbance_N" valueReference="56" causality="input" variability="continuous"
      description="External yaw moment on the boat">
      <Real start="0" unit="N.m"/></ScalarVariable>
    <!-- index 24 --><ScalarVariable name="x_meas" valueReference="57" causality="input" variability="continuous"
      description="Measured north position (control_mode = 1 only)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 25 --><ScalarVariable name="y_meas" valueReference="58" causality="input" variability="continuous"
      description="Measured east position (control_mode = 1 only)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 26 --><ScalarVariable name="psi_meas" valueReference="59" causality="input" variability="continuous"
      description="Measured heading from north (control_mode = 1 only)">
      <Real start="0" unit="rad" displayUnit="deg"/></ScalarVariable>
    <!-- index 27 --><ScalarVariable name="u_meas" valueReference="60" causality="input" variability="continuous"
      description="Measured surge velocity, body frame (control_mode = 1 only)">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 28 --><ScalarVariable name="v_meas" valueReference="61" causality="input" variability="continuous"
      description="Measured sway velocity, body frame (control_mode = 1 only)">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 29 --><ScalarVariable name="r_meas" valueReference="62" causality="input" variability="continuous"
      description="Measured yaw rate (control_mode = 1 only)">
      <Real start="0" unit="rad/s" displayUnit="deg/s"/></ScalarVariable>

    <!-- index 30 --><ScalarVariable name="x" valueReference="100" causality="output" variability="continuous" initial="calculated"
      description="Boat position, north">
      <Real unit="m"/></ScalarVariable>
    <!-- index 31 --><ScalarVariable name="y" valueReference="101" causality="output" variability="continuous" initial="calculated"
      description="Boat position, east">
      <Real unit="m"/></ScalarVariable>
    <!-- index 32 --><ScalarVariable name="psi" valueReference="102" causality="output" variability="continuous" initial="calculated"
      description="Boat heading from north towards east">
      <Real unit="rad" displayUnit="deg"/></ScalarVariable>
    <!-- index 33 --><ScalarVariable name="u" valueReference="103" causality="output" variability="continuous" initial="calculated"
      description="Surge velocity, body frame">
      <Real unit="m/s"/></ScalarVariable>
    <!-- index 34 --><ScalarVariable name="v" valueReference="104" causality="output" variability="continuous" initial="calculated"
      description="Sway velocity, body frame">
      <Real unit="m/s"/></ScalarVariable>
    <!-- index 35 --><ScalarVariable name="r" valueReference="105" causality="output" variability="continuous" initial="calculated"
      description="Yaw rate">
      <Real unit="rad/s" displayUnit="deg/s"/></ScalarVariable>
    <!-- index 36 --><ScalarVariable name="thrust_1" valueReference="106" causality="output" variability="continuous" initial="calculated"
      description="Thruster 1 force after constant-thrust fitting (on the level grid); 0 if the vessel has fewer thrusters">
      <Real unit="N"/></ScalarVariable>
    <!-- index 37 --><ScalarVariable name="thrust_2" valueReference="107" causality="output" variability="continuous" initial="calculated"
      description="Thruster 2 force after constant-thrust fitting (on the level grid); 0 if the vessel has fewer thrusters">
      <Real unit="N"/></ScalarVariable>
    <!-- index 38 --><ScalarVariable name="thrust_3" valueReference="108" causality="output" variability="continuous" initial="calculated"
      description="Thruster 3 force after constant-thrust fitting (on the level grid); 0 if the vessel has fewer thrusters">
      <Real unit="N"/></ScalarVariable>
    <!-- index 39 --><ScalarVariable name="thrust_cont_1" valueReference="109" causality="output" variability="continuous" initial="calculated"
      description="Thruster 1 force from the QP allocation (eq 14), before fitting">
      <Real unit="N"/></ScalarVariable>
    <!-- index 40 --><ScalarVariable name="thrust_cont_2" valueReference="110" causality="output" variability="continuous" initial="calculated"
      description="Thruster 2 force from the QP allocation (eq 14), before fitting">
      <Real unit="N"/></ScalarVariable>
    <!-- index 41 --><ScalarVariable name="thrust_cont_3" valueReference="111" causality="output" variability="continuous" initial="calculated"
      description="Thruster 3 force from the QP allocation (eq 14), before fitting">
      <Real unit="N"/></ScalarVariable>
    <!-- index 42 --><ScalarVariable name="Td_X" valueReference="112" causality="output" variability="continuous" initial="calculated"
      description="Desired surge force T_d from guidance, body frame">
      <Real unit="N"/></ScalarVariable>
    <!-- index 43 --><ScalarVariable name="Td_Y" valueReference="113" causality="output" variability="continuous" initial="calculated"
      description="Desired sway force T_d from guidance, body frame">
      <Real unit="N"/></ScalarVariable>
    <!-- index 44 --><ScalarVariable name="Td_N" valueReference="114" causality="output" variability="continuous" initial="calculated"
      description="Desired yaw moment T_d from guidance">
      <Real unit="N.m"/></ScalarVariable>
    <!-- index 45 --><ScalarVariable name="vd_x" valueReference="115" causality="output" variability="continuous" initial="calculated"
      description="Planned (disturbed flow) velocity at the boat, north (eq 43)">
      <Real unit="m/s"/></ScalarVariable>
    <!-- index 46 --><ScalarVariable name="vd_y" valueReference="116" causality="output" variability="continuous" initial="calculated"
      description="Planned (disturbed flow) velocity at the boat, east (eq 43)">
      <Real unit="m/s"/></ScalarVariable>
    <!-- index 47 --><ScalarVariable name="clearance" valueReference="117" causality="output" variability="continuous" initial="calculated"
      description="Distance from the boat to the nearest obstacle surface, negative inside">
      <Real unit="m"/></ScalarVariable>
    <!-- index 48 --><ScalarVariable name="distance_to_goal" valueReference="118" causality="output" variability="continuous" initial="calculated"
      description="Distance from the boat to the goal in the water plane">
      <Real unit="m"/></ScalarVariable>
    <!-- index 49 --><ScalarVariable name="arrived" valueReference="119" causality="output" variability="discrete" initial="calculated"
      description="The boat is within the scenario's goal tolerance of the goal">
      <Boolean/></ScalarVariable>
    <!-- index 50 --><ScalarVariable name="collided" valueReference="120" causality="output" variability="discrete" initial="calculated"
      description="The boat has touched an obstacle (latched; contact is terminal: the boat rests at the surface where it touched, and arrived stays false)">
      <Boolean/></ScalarVariable>
    <!-- index 51 --><ScalarVariable name="safety_interventions" valueReference="121" causality="output" variability="discrete" initial="calculated"
      description="Braking manoeuvres of the safety layer: the predicted stop would have entered the D0/2 band of an obstacle (each followed by a re-plan once stopped)">
      <Integer/></ScalarVariable>
    <!-- index 52 --><ScalarVariable name="replans" valueReference="122" causality="output" variability="discrete" initial="calculated"
      description="Re-plans from where the boat is (after braking, pushed off the path, a new goal)">
      <Integer/></ScalarVariable>
    <!-- index 53 --><ScalarVariable name="obstacle_clearance" valueReference="123" causality="output" variability="continuous" initial="calculated"
      description="Least distance from the boat to the hull of an active moving obstacle over the last communication step, in space-time (every internal step, the obstacles moving at their velocities); 1e9 while none is active">
      <Real unit="m"/></ScalarVariable>

    <!-- Moving harbour inputs (value references from 200): the person (target_*) and K = 8 moving
         obstacles obstacle_k_* (k = 1..8, value reference 210 + 10 (k - 1) + 0..5 for x, y, vx, vy,
         radius, active), so that a master can drive the traffic from another FMU. -->
    <!-- index 54 --><ScalarVariable name="target_x" valueReference="200" causality="input" variability="continuous"
      description="The person in the water, north position now (with target_y, target_vx, target_vy: the goal follows the person; once any target_* is set the goal inputs are not used). Between sets the FMU moves the person at target_vx, target_vy. Reads the goal until set">
      <Real start="40" unit="m"/></ScalarVariable>
    <!-- index 55 --><ScalarVariable name="target_y" valueReference="201" causality="input" variability="continuous"
      description="The person in the water, east position now (see target_x)">
      <Real start="40" unit="m"/></ScalarVariable>
    <!-- index 56 --><ScalarVariable name="target_vx" valueReference="202" causality="input" variability="continuous"
      description="The person's drift over ground, north (current plus leeway); a drifting person (speed above 1 mm/s) switches on the moving-harbour re-planning and the boat aims at the meeting point (intercept)">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 57 --><ScalarVariable name="target_vy" valueReference="203" causality="input" variability="continuous"
      description="The person's drift over ground, east (see target_vx)">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 58 --><ScalarVariable name="obstacle_1_x" valueReference="210" causality="input" variability="continuous"
      description="Moving obstacle 1: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 59 --><ScalarVariable name="obstacle_1_y" valueReference="211" causality="input" variability="continuous"
      description="Moving obstacle 1: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 60 --><ScalarVariable name="obstacle_1_vx" valueReference="212" causality="input" variability="continuous"
      description="Moving obstacle 1: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 61 --><ScalarVariable name="obstacle_1_vy" valueReference="213" causality="input" variability="continuous"
      description="Moving obstacle 1: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 62 --><ScalarVariable name="obstacle_1_radius" valueReference="214" causality="input" variability="continuous"
      description="Moving obstacle 1: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 63 --><ScalarVariable name="obstacle_1_active" valueReference="215" causality="input" variability="discrete"
      description="Moving obstacle 1 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 64 --><ScalarVariable name="obstacle_2_x" valueReference="220" causality="input" variability="continuous"
      description="Moving obstacle 2: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 65 --><ScalarVariable name="obstacle_2_y" valueReference="221" causality="input" variability="continuous"
      description="Moving obstacle 2: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 66 --><ScalarVariable name="obstacle_2_vx" valueReference="222" causality="input" variability="continuous"
      description="Moving obstacle 2: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 67 --><ScalarVariable name="obstacle_2_vy" valueReference="223" causality="input" variability="continuous"
      description="Moving obstacle 2: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 68 --><ScalarVariable name="obstacle_2_radius" valueReference="224" causality="input" variability="continuous"
      description="Moving obstacle 2: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 69 --><ScalarVariable name="obstacle_2_active" valueReference="225" causality="input" variability="discrete"
      description="Moving obstacle 2 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 70 --><ScalarVariable name="obstacle_3_x" valueReference="230" causality="input" variability="continuous"
      description="Moving obstacle 3: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 71 --><ScalarVariable name="obstacle_3_y" valueReference="231" causality="input" variability="continuous"
      description="Moving obstacle 3: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 72 --><ScalarVariable name="obstacle_3_vx" valueReference="232" causality="input" variability="continuous"
      description="Moving obstacle 3: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 73 --><ScalarVariable name="obstacle_3_vy" valueReference="233" causality="input" variability="continuous"
      description="Moving obstacle 3: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 74 --><ScalarVariable name="obstacle_3_radius" valueReference="234" causality="input" variability="continuous"
      description="Moving obstacle 3: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 75 --><ScalarVariable name="obstacle_3_active" valueReference="235" causality="input" variability="discrete"
      description="Moving obstacle 3 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 76 --><ScalarVariable name="obstacle_4_x" valueReference="240" causality="input" variability="continuous"
      description="Moving obstacle 4: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 77 --><ScalarVariable name="obstacle_4_y" valueReference="241" causality="input" variability="continuous"
      description="Moving obstacle 4: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 78 --><ScalarVariable name="obstacle_4_vx" valueReference="242" causality="input" variability="continuous"
      description="Moving obstacle 4: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 79 --><ScalarVariable name="obstacle_4_vy" valueReference="243" causality="input" variability="continuous"
      description="Moving obstacle 4: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 80 --><ScalarVariable name="obstacle_4_radius" valueReference="244" causality="input" variability="continuous"
      description="Moving obstacle 4: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 81 --><ScalarVariable name="obstacle_4_active" valueReference="245" causality="input" variability="discrete"
      description="Moving obstacle 4 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 82 --><ScalarVariable name="obstacle_5_x" valueReference="250" causality="input" variability="continuous"
      description="Moving obstacle 5: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 83 --><ScalarVariable name="obstacle_5_y" valueReference="251" causality="input" variability="continuous"
      description="Moving obstacle 5: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 84 --><ScalarVariable name="obstacle_5_vx" valueReference="252" causality="input" variability="continuous"
      description="Moving obstacle 5: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 85 --><ScalarVariable name="obstacle_5_vy" valueReference="253" causality="input" variability="continuous"
      description="Moving obstacle 5: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 86 --><ScalarVariable name="obstacle_5_radius" valueReference="254" causality="input" variability="continuous"
      description="Moving obstacle 5: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 87 --><ScalarVariable name="obstacle_5_active" valueReference="255" causality="input" variability="discrete"
      description="Moving obstacle 5 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 88 --><ScalarVariable name="obstacle_6_x" valueReference="260" causality="input" variability="continuous"
      description="Moving obstacle 6: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 89 --><ScalarVariable name="obstacle_6_y" valueReference="261" causality="input" variability="continuous"
      description="Moving obstacle 6: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 90 --><ScalarVariable name="obstacle_6_vx" valueReference="262" causality="input" variability="continuous"
      description="Moving obstacle 6: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 91 --><ScalarVariable name="obstacle_6_vy" valueReference="263" causality="input" variability="continuous"
      description="Moving obstacle 6: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 92 --><ScalarVariable name="obstacle_6_radius" valueReference="264" causality="input" variability="continuous"
      description="Moving obstacle 6: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 93 --><ScalarVariable name="obstacle_6_active" valueReference="265" causality="input" variability="discrete"
      description="Moving obstacle 6 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 94 --><ScalarVariable name="obstacle_7_x" valueReference="270" causality="input" variability="continuous"
      description="Moving obstacle 7: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 95 --><ScalarVariable name="obstacle_7_y" valueReference="271" causality="input" variability="continuous"
      description="Moving obstacle 7: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 96 --><ScalarVariable name="obstacle_7_vx" valueReference="272" causality="input" variability="continuous"
      description="Moving obstacle 7: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 97 --><ScalarVariable name="obstacle_7_vy" valueReference="273" causality="input" variability="continuous"
      description="Moving obstacle 7: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 98 --><ScalarVariable name="obstacle_7_radius" valueReference="274" causality="input" variability="continuous"
      description="Moving obstacle 7: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 99 --><ScalarVariable name="obstacle_7_active" valueReference="275" causality="input" variability="discrete"
      description="Moving obstacle 7 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
    <!-- index 100 --><ScalarVariable name="obstacle_8_x" valueReference="280" causality="input" variability="continuous"
      description="Moving obstacle 8: north position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 101 --><ScalarVariable name="obstacle_8_y" valueReference="281" causality="input" variability="continuous"
      description="Moving obstacle 8: east position of its centre as of the time it was set (the FMU moves it at its velocity until it is set again)">
      <Real start="0" unit="m"/></ScalarVariable>
    <!-- index 102 --><ScalarVariable name="obstacle_8_vx" valueReference="282" causality="input" variability="continuous"
      description="Moving obstacle 8: velocity over ground, north">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 103 --><ScalarVariable name="obstacle_8_vy" valueReference="283" causality="input" variability="continuous"
      description="Moving obstacle 8: velocity over ground, east">
      <Real start="0" unit="m/s"/></ScalarVariable>
    <!-- index 104 --><ScalarVariable name="obstacle_8_radius" valueReference="284" causality="input" variability="continuous"
      description="Moving obstacle 8: radius of its round hull (> 0)">
      <Real start="1" unit="m"/></ScalarVariable>
    <!-- index 105 --><ScalarVariable name="obstacle_8_active" valueReference="285" causality="input" variability="discrete"
      description="Moving obstacle 8 of 8 (another vessel): true = it is there: the boat re-plans around it every control slot to keep D0 from its hull (predicted at constant velocity); false = ignored">
      <Boolean start="false"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="30"/> <Unknown index="31"/> <Unknown index="32"/> <Unknown index="33"/>
      <Unknown index="34"/> <Unknown index="35"/> <Unknown index="36"/> <Unknown index="37"/>
      <Unknown index="38"/> <Unknown index="39"/> <Unknown index="40"/> <Unknown index="41"/>
      <Unknown index="42"/> <Unknown index="43"/> <Unknown index="44"/> <Unknown index="45"/>
      <Unknown index="46"/> <Unknown index="47"/> <Unknown index="48"/> <Unknown index="49"/>
      <Unknown index="50"/> <Unknown index="51"/> <Unknown index="52"/> <Unknown index="53"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="30"/> <Unknown index="31"/> <Unknown index="32"/> <Unknown index="33"/>
      <Unknown index="34"/> <Unknown index="35"/> <Unknown index="36"/> <Unknown index="37"/>
      <Unknown index="38"/> <Unknown index="39"/> <Unknown index="40"/> <Unknown index="41"/>
      <Unknown index="42"/> <Unknown index="43"/> <Unknown index="44"/> <Unknown index="45"/>
      <Unknown index="46"/> <Unknown index="47"/> <Unknown index="48"/> <Unknown index="49"/>
      <Unknown index="50"/> <Unknown index="51"/> <Unknown index="52"/> <Unknown index="53"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
