<?xml version="1.0" encoding="UTF-8"?>
<!-- The FMI 3.0 frame of MagPipe's model description: the header and capabilities. Units, types,
     log categories and the default experiment are those of the FMI 2.0 frame fmi2.xml; the
     variables and the model structure come from the one variable list modelDescription/variables.rs
     (modelDescription/fmi3.rs fills in the @ markers). cargo xtask fmu with option fmi3 ships it. -->
<fmiModelDescription
  fmiVersion="3.0"
  modelName="MagPipe"
  instantiationToken="{9c2d4e71-3a5b-4f0e-@TOKEN}"
  description="Geometrically exact model of a cantilevered hard-magnetic soft (HMS) pipe conveying fluid in a uniform magnetic field (Chen, Wang and Peng), Galerkin discretised; time in seconds, t = T0 tau"
  version="0.1.0"
  generationTool="magpipe xtask (from modelDescription/variables.rs)"
  variableNamingConvention="structured">

  <ModelExchange
    modelIdentifier="MagPipe3"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    needsCompletedIntegratorStep="false"/>

  <CoSimulation
    modelIdentifier="MagPipe3"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="0"
    providesIntermediateUpdate="false"
    hasEventMode="false"/>

  <!-- @FROM_FMI2 -->

  <!-- @MODEL_VARIABLES -->

  <!-- @MODEL_STRUCTURE -->

</fmiModelDescription>
