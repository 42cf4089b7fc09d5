<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Model Exchange description of bouncing_ball.c; $guid is filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="BouncingBall" guid="$guid"
    description="Ball bouncing on the floor: der(h) = v, der(v) = -g; v := -e v at h = 0"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
    numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="$model_identifier" completedIntegratorStepNotNeeded="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="h" valueReference="0" causality="output" variability="continuous" initial="calculated" description="height above the floor"><Real unit="m"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="calculated" description="vertical velocity, up positive"><Real unit="m/s"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real unit="m/s2" derivative="3"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="gravity"><Real unit="m/s2" start="9.81"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="e" valueReference="5" causality="parameter" variability="tunable" initial="exact" description="coefficient of restitution"><Real start="0.7" min="0" max="1"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="h0" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="initial height (dropped at rest)"><Real unit="m" start="1.0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="v_min" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="the ball rests once its rebound speed is below this"><Real unit="m/s" start="0.1"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="t_catch" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="time event: the ball is caught and held from then on"><Real unit="s" start="1e30"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1" dependencies="7"/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
