<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Co-Simulation description of vanderpol_cs.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="VanDerPolCS" guid="$guid"
    description="Van der Pol oscillator with diffusive coupling inputs, one RK4 step per doStep"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x0" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="2"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="x1" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="u0" valueReference="2" causality="input" variability="continuous" description="coupling target of x0"><Real start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="u1" valueReference="3" causality="input" variability="continuous" description="coupling target of x1"><Real start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="mu" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="k" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="coupling gain, 1/s"><Real start="0.1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
