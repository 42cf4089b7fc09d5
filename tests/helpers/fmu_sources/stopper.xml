<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Co-Simulation description of stopper.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="Stopper" guid="$guid"
    description="x = t; ends the simulation at stop_time (fmi2Discard + fmi2Terminated)"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="stop_time" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e30"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="1" dependencies=""/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
