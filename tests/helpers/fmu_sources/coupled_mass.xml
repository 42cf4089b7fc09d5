<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Co-Simulation description of coupled_mass.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="CoupledMass" guid="$guid"
    description="mass on a wall spring, coupled by a spring-damper to an input position (RK4 sub-steps)"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canInterpolateInputs="true"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated" description="position, m"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="v" valueReference="1" causality="output" variability="continuous" initial="calculated" description="velocity, m/s"><Real/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x_in" valueReference="2" causality="input" variability="continuous" description="position of the other end of the coupling spring, m"><Real start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="v_in" valueReference="3" causality="input" variability="continuous" description="velocity of the other end, m/s"><Real start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="m" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="mass, kg"><Real start="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="k_w" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="wall spring, N/m"><Real start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="d_w" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="wall damper, N s/m"><Real start="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="k_c" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="coupling spring, N/m"><Real start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="d_c" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="coupling damper, N s/m"><Real start="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="x0" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="initial position, m"><Real start="0"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="v0" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="initial velocity, m/s"><Real start="0"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="max_substep" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="longest internal RK4 step, s"><Real start="1e-4"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="10"/>
      <Unknown index="2" dependencies="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
