<?xml version="1.0" encoding="UTF-8"?>
<!-- The one list of MagPipe's variables, as a template for N modes (modelDescription/expand.rs
     fills in the @ markers: the continuous states q, p and their derivatives for the build's N,
     MAGPIPE_MODES, default 3). build.rs expands and checks it and generates the Rust table of
     value references (src/fmi2/variables.rs); cargo xtask fmu with option modes N ships the expansion.
     Edit here only; see docs/fmu.md. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="MagPipe"
  guid="{4b1e7c63-8e5f-4c9b-8d72-3f6e9b8c50@GUIDN}"
  description="Geometrically exact model of a cantilevered hard-magnetic soft (HMS) pipe conveying fluid in a uniform magnetic field (Chen, Wang and Peng), Galerkin discretised; time in seconds, t = T0 tau"
  version="0.1.0"
  generationTool="magpipe (hand-written modelDescription, checked by build.rs)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="MagPipe"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <CoSimulation
    modelIdentifier="MagPipe"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="true"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="T">
      <BaseUnit kg="1" s="-2" A="-1"/>
      <DisplayUnit name="mT" factor="1000"/>
    </Unit>
    <Unit name="1/T">
      <BaseUnit kg="-1" s="2" A="1"/>
      <DisplayUnit name="1/mT" factor="0.001"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="ModelRung" description="The rung of the model ladder">
      <Enumeration>
        <Item name="exact" value="0" description="the geometrically exact model"/>
        <Item name="cubic" value="1" description="the equation of motion truncated at third order in theta"/>
        <Item name="linear" value="2" description="linearised about the equilibrium of the current inputs (co-simulation only)"/>
        <Item name="quasistatic" value="3" description="the static equilibrium at each communication point (co-simulation only)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="Integrator" description="The co-simulation integrator">
      <Enumeration>
        <Item name="auto" value="0" description="DOP853 until stiffness is detected, then Radau IIA 5"/>
        <Item name="rk4" value="1" description="classical Runge-Kutta 4 with the fixed step rk4_step"/>
        <Item name="dopri5" value="2" description="Dormand-Prince 5(4)"/>
        <Item name="radau5" value="3" description="Radau IIA order 5 (implicit)"/>
        <Item name="dop853" value="4" description="Dormand-Prince 8(5,3)"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="InitialState" description="The state at the start">
      <Enumeration>
        <Item name="straight" value="0" description="the straight pipe at rest"/>
        <Item name="equilibrium" value="1" description="at rest in the equilibrium of the start inputs (the branch rule)"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: rejected calls and values, failed steps (always reported)"/>
    <Category name="logStatusWarning" description="Warnings: ignored input derivatives, failed stability analyses"/>
    <Category name="logSolver" description="Integrator work per communication step and initialisation details"/>
    <Category name="logAll" description="Every FMI call with its arguments"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="60" tolerance="1e-6" stepSize="0.01"/>

  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="v" valueReference="0" causality="input" variability="continuous"
      description="Dimensionless flow velocity v = sqrt(M/EI) U L (U in m/s = v / (L sqrt(M/EI))); a jump between steps applies the flow impulse (see flow_impulse), fmi2SetRealInputDerivatives gives a ramp inside the step">
      <Real start="0" quantity="DimensionlessFlowVelocity" unit="1" min="0" max="20"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="Ba" valueReference="1" causality="input" variability="continuous"
      description="Magnitude of the applied uniform magnetic field B^a; the dimensionless magnetic load is P = P_per_Ba * Ba">
      <Real start="0" quantity="MagneticFluxDensity" unit="T" displayUnit="mT" min="-0.0829" max="0.0829"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="alpha" valueReference="2" causality="input" variability="continuous"
      description="Angle between the applied field and the undeformed pipe axis x0 (gravity points along +x0)">
      <Real start="0" quantity="Angle" unit="rad" displayUnit="deg" min="-1000" max="1000"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="beta" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="Mass ratio beta = M/(m+M) of fluid to pipe plus fluid (paper's value)">
      <Real start="0.142" unit="1" min="0" max="1"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="gamma" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="Gravity group gamma = (m+M) L^3 g / EI (paper's value)">
      <Real start="18.9" unit="1" min="-10000" max="10000"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="mu" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Kelvin-Voigt damping group mu = sqrt(EI/(m+M)) a / L^2 (paper's value)">
      <Real start="0.005" unit="1" min="0" max="10"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="S" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Number of equal segments with alternating magnetisation">
      <Integer start="1" min="1" max="64"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="N" valueReference="21" causality="parameter" variability="fixed" initial="exact"
      description="Number of Galerkin modes (structural: fixes the size of the state; set before initialisation)">
      <Integer start="@MODES" min="1" max="32"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="P_per_Ba" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Magnetic load per tesla of applied field, A L^2 B^r / (EI mu_0); default from the elastomer pipe carrying water (docs/fmu.md)">
      <Real start="241.358611401" unit="1/T"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="T0" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Time scale T0 = L^2 sqrt((m+M)/EI): FMU time t = T0 tau; default from the elastomer pipe carrying water (docs/fmu.md)">
      <Real start="0.951601166276" quantity="Time" unit="s" min="1e-9"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="L" valueReference="15" causality="parameter" variability="fixed" initial="exact"
      description="Pipe length (scales tip_x, tip_y, shape_x, shape_y to metres)">
      <Real start="0.47" quantity="Length" unit="m" displayUnit="mm" min="0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="model" valueReference="22" causality="parameter" variability="fixed" initial="exact"
      description="Model ladder: 0 = exact, 1 = cubic Taylor truncation, 2 = linearised about the static equilibrium of the current inputs, 3 = quasistatic (static equilibrium at each communication point; valid below v_cr for slow inputs)">
      <Enumeration declaredType="ModelRung" start="0"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="solver" valueReference="23" causality="parameter" variability="fixed" initial="exact"
      description="Time integrator: 0 = automatic (DOP853, switching once to Radau IIA 5 when its steps are limited by stability), 1 = RK4 with fixed step rk4_step, 2 = DOPRI5, 3 = Radau IIA 5 (implicit), 4 = DOP853; the adaptive ones use relative tolerance 'tolerance'">
      <Enumeration declaredType="Integrator" start="0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="tolerance" valueReference="16" causality="parameter" variability="fixed" initial="exact"
      description="Relative tolerance of the adaptive integrator (absolute tolerance = tolerance / 100); a tolerance given to fmi2SetupExperiment overrides it">
      <Real start="1e-06" unit="1" min="1e-14" max="1"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="rk4_step" valueReference="17" causality="parameter" variability="fixed" initial="exact"
      description="Largest RK4 step in units of tau (solver = 1)">
      <Real start="0.01" unit="1" min="0"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="nodes_per_panel" valueReference="24" causality="parameter" variability="fixed" initial="exact"
      description="Gauss-Legendre nodes per quadrature panel; 0 = the measured default for N">
      <Integer start="0" min="0" max="64"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="initial_state" valueReference="25" causality="parameter" variability="fixed" initial="exact"
      description="Initial condition: 0 = straight pipe at rest, 1 = at rest in the equilibrium of the start inputs by the branch rule (fmi2Warning where no stable one is left)">
      <Enumeration declaredType="InitialState" start="0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="initial_perturbation" valueReference="18" causality="parameter" variability="fixed" initial="exact"
      description="Added to the first generalised coordinate q1 at initialisation (lets flutter start from an unstable equilibrium)">
      <Real start="0" unit="1" min="-10" max="10"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="flow_impulse" valueReference="30" causality="parameter" variability="fixed" initial="exact"
      description="If true, a jump of v between communication steps applies the exact momentum change M dp = -sqrt(beta) dv g(q); if false, v jumps without impulse">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="zeta1" valueReference="100" causality="output" variability="continuous" initial="calculated"
      description="Longitudinal tip displacement, dimensionless: zeta1 = Int_0^1 cos(theta) dxi - 1">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="eta1" valueReference="101" causality="output" variability="continuous" initial="calculated"
      description="Transverse tip displacement, dimensionless: eta1 = Int_0^1 sin(theta) dxi">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="theta1" valueReference="102" causality="output" variability="continuous" initial="calculated"
      description="Tip rotation theta(1)">
      <Real quantity="Angle" unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="tip_x" valueReference="103" causality="output" variability="continuous" initial="calculated"
      description="Tip position along x0: L (1 + zeta1)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="tip_y" valueReference="104" causality="output" variability="continuous" initial="calculated"
      description="Tip position across the axis: L eta1">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="critical_velocity" valueReference="105" causality="output" variability="continuous" initial="calculated"
      description="Critical flow velocity v_cr (dimensionless) at the current Ba and alpha: loss of stability of the static equilibrium; 30 (the end of the scan) if stable up to v = 30">
      <Real quantity="DimensionlessFlowVelocity" unit="1"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="stability_margin" valueReference="106" causality="output" variability="continuous" initial="calculated"
      description="Largest real part of the eigenvalues, in 1/s, of the linearisation about the equilibrium of the current inputs (the branch rule); positive means that equilibrium is unstable, -1/margin is the slowest decay time of small motions about it">
      <Real quantity="GrowthRate" unit="1/s"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="shape_x[0]" valueReference="200" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 0/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="shape_x[1]" valueReference="201" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 1/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="shape_x[2]" valueReference="202" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 2/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="shape_x[3]" valueReference="203" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 3/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="shape_x[4]" valueReference="204" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 4/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="shape_x[5]" valueReference="205" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 5/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="shape_x[6]" valueReference="206" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 6/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="shape_x[7]" valueReference="207" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 7/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="shape_x[8]" valueReference="208" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 8/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="shape_x[9]" valueReference="209" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 9/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="shape_x[10]" valueReference="210" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 10/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="shape_x[11]" valueReference="211" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 11/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="shape_x[12]" valueReference="212" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 12/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="shape_x[13]" valueReference="213" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 13/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="shape_x[14]" valueReference="214" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 14/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="shape_x[15]" valueReference="215" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 15/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="shape_x[16]" valueReference="216" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 16/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="shape_x[17]" valueReference="217" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 17/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="shape_x[18]" valueReference="218" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 18/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="shape_x[19]" valueReference="219" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 19/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="shape_x[20]" valueReference="220" causality="output" variability="continuous" initial="calculated"
      description="Centreline x0 coordinate at xi = 20/20: L Int_0^xi cos(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="shape_y[0]" valueReference="300" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 0/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="shape_y[1]" valueReference="301" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 1/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="shape_y[2]" valueReference="302" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 2/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="shape_y[3]" valueReference="303" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 3/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="shape_y[4]" valueReference="304" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 4/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="shape_y[5]" valueReference="305" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 5/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="shape_y[6]" valueReference="306" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 6/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="shape_y[7]" valueReference="307" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 7/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="shape_y[8]" valueReference="308" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 8/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="shape_y[9]" valueReference="309" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 9/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="shape_y[10]" valueReference="310" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 10/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="shape_y[11]" valueReference="311" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 11/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="shape_y[12]" valueReference="312" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 12/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="shape_y[13]" valueReference="313" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 13/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="shape_y[14]" valueReference="314" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 14/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="shape_y[15]" valueReference="315" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 15/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="shape_y[16]" valueReference="316" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 16/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="shape_y[17]" valueReference="317" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 17/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="shape_y[18]" valueReference="318" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 18/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 67 -->
    <ScalarVariable name="shape_y[19]" valueReference="319" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 19/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 68 -->
    <ScalarVariable name="shape_y[20]" valueReference="320" causality="output" variability="continuous" initial="calculated"
      description="Centreline transverse coordinate at xi = 20/20: L Int_0^xi sin(theta)">
      <Real quantity="Length" unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 69 -->
    <ScalarVariable name="coil_time_constant" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Coil time constant: the applied field (Ba, alpha) follows its command as an exact first-order lag with this time constant; 0 = no lag (the field jumps with the command). Co-simulation only (Model Exchange requires 0)">
      <Real start="0" quantity="Time" unit="s" displayUnit="ms" min="0"/>
    </ScalarVariable>
    <!-- 70 -->
    <ScalarVariable name="max_rhs_per_step" valueReference="26" causality="parameter" variability="fixed" initial="exact"
      description="Work limit of one fmi2DoStep: at most this many right-hand-side evaluations (an analytic Jacobian counts as 20); beyond it the step returns fmi2Discard with a message. 0 = automatic: 5e7 / (N x quadrature nodes), a few seconds per step at every N">
      <Integer start="0" min="0"/>
    </ScalarVariable>
    <!-- 71 -->
    <ScalarVariable name="buckling_side" valueReference="27" causality="parameter" variability="fixed" initial="exact"
      description="Side taken at a symmetric branch point of the static equilibria where both sides are stable (e.g. S = 1, alpha = pi past P = 7.45): +1 the side with eta1 &gt; 0, -1 the side with eta1 &lt; 0 (0 is refused)">
      <Integer start="1" min="-1" max="1"/>
    </ScalarVariable>
    <!-- 72 -->
    <ScalarVariable name="instability" valueReference="107" causality="output" variability="discrete" initial="calculated"
      description="How the equilibrium of the current Ba and alpha loses stability at critical_velocity as v rises: 0 stable up to v = 30, 1 flutter (Hopf), 2 divergence or fold with no stable equilibrium to go to">
      <Integer/>
    </ScalarVariable>
    <!-- 73 -->
    <ScalarVariable name="stable_equilibria" valueReference="108" causality="output" variability="discrete" initial="calculated"
      description="Number of stable static equilibria the branch search finds at the current inputs; 2 or more: bistable, the pipe can snap between them">
      <Integer/>
    </ScalarVariable>
    <!-- @STATES -->
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="20" dependencies="@q"/>
      <Unknown index="21" dependencies="@q"/>
      <Unknown index="22" dependencies="@q"/>
      <Unknown index="23" dependencies="@q"/>
      <Unknown index="24" dependencies="@q"/>
      <Unknown index="25" dependencies="2 3"/>
      <Unknown index="26" dependencies="1 2 3"/>
      <Unknown index="27" dependencies="@q"/>
      <Unknown index="28" dependencies="@q"/>
      <Unknown index="29" dependencies="@q"/>
      <Unknown index="30" dependencies="@q"/>
      <Unknown index="31" dependencies="@q"/>
      <Unknown index="32" dependencies="@q"/>
      <Unknown index="33" dependencies="@q"/>
      <Unknown index="34" dependencies="@q"/>
      <Unknown index="35" dependencies="@q"/>
      <Unknown index="36" dependencies="@q"/>
      <Unknown index="37" dependencies="@q"/>
      <Unknown index="38" dependencies="@q"/>
      <Unknown index="39" dependencies="@q"/>
      <Unknown index="40" dependencies="@q"/>
      <Unknown index="41" dependencies="@q"/>
      <Unknown index="42" dependencies="@q"/>
      <Unknown index="43" dependencies="@q"/>
      <Unknown index="44" dependencies="@q"/>
      <Unknown index="45" dependencies="@q"/>
      <Unknown index="46" dependencies="@q"/>
      <Unknown index="47" dependencies="@q"/>
      <Unknown index="48" dependencies="@q"/>
      <Unknown index="49" dependencies="@q"/>
      <Unknown index="50" dependencies="@q"/>
      <Unknown index="51" dependencies="@q"/>
      <Unknown index="52" dependencies="@q"/>
      <Unknown index="53" dependencies="@q"/>
      <Unknown index="54" dependencies="@q"/>
      <Unknown index="55" dependencies="@q"/>
      <Unknown index="56" dependencies="@q"/>
      <Unknown index="57" dependencies="@q"/>
      <Unknown index="58" dependencies="@q"/>
      <Unknown index="59" dependencies="@q"/>
      <Unknown index="60" dependencies="@q"/>
      <Unknown index="61" dependencies="@q"/>
      <Unknown index="62" dependencies="@q"/>
      <Unknown index="63" dependencies="@q"/>
      <Unknown index="64" dependencies="@q"/>
      <Unknown index="65" dependencies="@q"/>
      <Unknown index="66" dependencies="@q"/>
      <Unknown index="67" dependencies="@q"/>
      <Unknown index="68" dependencies="@q"/>
      <Unknown index="72" dependencies="2 3"/>
      <Unknown index="73" dependencies="1 2 3"/>
    </Outputs>
    <!-- @DERIVATIVES -->
    <InitialUnknowns>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <!-- @INITIAL_STATES -->
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
