<?xml version="1.0" encoding="UTF-8"?>
<!-- The FMI 2.0 frame of MagPipe's model description: capabilities, units, types, log
     categories, default experiment. The variables and the model structure come from the one
     variable list modelDescription/variables.rs (modelDescription/fmi2.rs fills in the @ markers,
     with the continuous states q, p and their derivatives for the build's N, MAGPIPE_MODES,
     default 3). build.rs emits and checks the result; cargo xtask fmu ships it. See docs/fmu.md. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="MagPipe"
  guid="{4b1e7c63-8e5f-4c9b-@GUIDN}"
  description="Geometrically exact model of a cantilevered hard-magnetic soft (HMS) pipe conveying fluid in a uniform magnetic field (Chen, Wang and Peng), Galerkin discretised; time in seconds, t = T0 tau"
  version="0.1.0"
  generationTool="magpipe build.rs (from modelDescription/variables.rs)"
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
    <Unit name="1/rad">
      <BaseUnit rad="-1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="ModelRung" description="The rung of the model ladder">
      <Enumeration>
        <Item name="exact" value="0" description="the geometrically exact model"/>
        <Item name="cubic" value="1" description="the equation of motion truncated at third order in theta"/>
        <Item name="linear" value="2" description="linearised about the equilibrium of the current inputs (co-simulation only)"/>
        <Item name="quasistatic" value="3" description="the static equilibrium at each communication point (co-simulation only)"/>
        <Item name="auto" value="4" description="at each communication step the cheapest of exact, linear and quasistatic within model_tolerance (co-simulation only)"/>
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
    <Category name="logModelSwitch" description="model = auto: each switch of rungs with its reason"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="60" tolerance="1e-6" stepSize="0.01"/>
  <!-- @MODEL_VARIABLES -->

  <!-- @MODEL_STRUCTURE -->

</fmiModelDescription>
