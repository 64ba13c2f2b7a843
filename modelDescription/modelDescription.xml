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
  guid="{8c4e2f6a-51d3-4b7e-9a0c-3f1d6e5b2a90}"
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
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="30"/> <Unknown index="31"/> <Unknown index="32"/> <Unknown index="33"/>
      <Unknown index="34"/> <Unknown index="35"/> <Unknown index="36"/> <Unknown index="37"/>
      <Unknown index="38"/> <Unknown index="39"/> <Unknown index="40"/> <Unknown index="41"/>
      <Unknown index="42"/> <Unknown index="43"/> <Unknown index="44"/> <Unknown index="45"/>
      <Unknown index="46"/> <Unknown index="47"/> <Unknown index="48"/> <Unknown index="49"/>
      <Unknown index="50"/> <Unknown index="51"/> <Unknown index="52"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="30"/> <Unknown index="31"/> <Unknown index="32"/> <Unknown index="33"/>
      <Unknown index="34"/> <Unknown index="35"/> <Unknown index="36"/> <Unknown index="37"/>
      <Unknown index="38"/> <Unknown index="39"/> <Unknown index="40"/> <Unknown index="41"/>
      <Unknown index="42"/> <Unknown index="43"/> <Unknown index="44"/> <Unknown index="45"/>
      <Unknown index="46"/> <Unknown index="47"/> <Unknown index="48"/> <Unknown index="49"/>
      <Unknown index="50"/> <Unknown index="51"/> <Unknown index="52"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
