<?xml version="1.0" ?>
<commonRoad benchmarkID="SOE_Test-1_1_T-1" commonRoadVersion="2020a" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound><point><x>0.0</x><y>1.75</y></point><point><x>25.0</x><y>1.75</y></point><point><x>50.0</x><y>1.75</y></point><point><x>75.0</x><y>1.75</y></point><point><x>100.0</x><y>1.75</y></point></leftBound>
    <rightBound><point><x>0.0</x><y>-1.75</y></point><point><x>25.0</x><y>-1.75</y></point><point><x>50.0</x><y>-1.75</y></point><point><x>75.0</x><y>-1.75</y></point><point><x>100.0</x><y>-1.75</y></point></rightBound>
    <successor ref="2"/>
  </lanelet>
  <lanelet id="2">
    <leftBound><point><x>100.0</x><y>1.75</y></point><point><x>125.0</x><y>1.75</y></point><point><x>150.0</x><y>1.75</y></point><point><x>175.0</x><y>1.75</y></point><point><x>200.0</x><y>1.75</y></point></leftBound>
    <rightBound><point><x>100.0</x><y>-1.75</y></point><point><x>125.0</x><y>-1.75</y></point><point><x>150.0</x><y>-1.75</y></point><point><x>175.0</x><y>-1.75</y></point><point><x>200.0</x><y>-1.75</y></point></rightBound>
    <predecessor ref="1"/>
  </lanelet>
  <dynamicObstacle id="101">
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>1.9</width></rectangle></shape>
    <initialState><position><point><x>20.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>0</exact></time><velocity><exact>8.0</exact></velocity></initialState>
    <trajectory>
      <state><position><point><x>20.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>1</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>21.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>2</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>22.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>3</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>23.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>4</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>24.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>5</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>24.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>6</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>25.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>7</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>26.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>8</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>27.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>9</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>28.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>10</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>28.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>11</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>29.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>12</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>30.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>13</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>31.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>14</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>32.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>15</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>32.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>16</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>33.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>17</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>34.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>18</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>35.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>19</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>36.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>20</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>36.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>21</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>37.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>22</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>38.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>23</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>39.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>24</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>40.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>25</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>40.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>26</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>41.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>27</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>42.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>28</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>43.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>29</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>44.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>30</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>44.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>31</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>45.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>32</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>46.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>33</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>47.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>34</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>48.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>35</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>48.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>36</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>49.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>37</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>50.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>38</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>51.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>39</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>52.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>40</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>52.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>41</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>53.6</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>42</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>54.4</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>43</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>55.2</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>44</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>56.0</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>45</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>56.8</x><y>0.0</y></point></position><orientation><exact>0.0</exact></orientation><time><exact>46</exact></time><velocity><exact>8.0</exact></velocity></state>
      <state><position><point><x>57.6</x><y>0.0</y></point></position><or